"""What every shader is given: one ``ShadingInputs`` record, and the ``EyeMesh`` in it.

A shader is a function ``shade(inputs: ShadingInputs) -> (P, 3)`` colours in [0, 1] of the
covered pixels (in the order of ``inputs.frags.pixels``). Everything a shader may need
travels in the record, so a new input (a back material, vertex colours, a shadow query)
is a new field here that reaches every shader without a new argument anywhere.

Shadows (``ShadingInputs.shadow``): a ``Visibility`` function says how much of each light
reaches given eye-space points (a shadow map's test or shadow rays). As OpenGL applies a
shadow map per fragment, every shader asks it per covered pixel (sample), at the surface
point (perspective-correct, whatever ``render.interpolation``): Phong lights each pixel with
its visibility. Flat and Gouraud light their faces or corners before any visibility is known
(as a GL vertex stage does), so they light them L + 1 times over, lights 0 .. i unshadowed
and the rest ambient-only, giving colours C_{-1} = A (every light in shadow), C_0, ...,
C_{L-1} = C (none), each clamped as GL clamps vertex colours; a pixel's colour is then
A + sum_i v_i (C_i - C_{i-1}), each term interpolated as the colour is, clamped to [0, 1].
Every light lit gives exactly the unshadowed colour (the sum telescopes), every light in
shadow the ambient-only one, and with one light it is A + v (C - A). (With several lights
and colours past 1 at a corner, a partly shadowed mix depends on the lights' order: the
clamp is taken at the corners. Lighting the corners with their own visibility and
interpolating instead would smear each shadow edge across whole faces: a shadow is a
per-fragment test.)
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ...camera import transform_rows
from ...errors import MeshlightError
from ...mesh import frozen, unsigned_max
from ...scene import ColorMaterial, LightModel, Material, RenderSpec
from ..fragments import Fragments
from ..interpolate import at_pixels
from ..lighting import light
from ..lights import EyeLights
from ..materials import IdentityMemo, MaterialIndex, MaterialRuns, SurfaceMaterial

Visibility = Callable[[np.ndarray], np.ndarray]
"""visibility(points_eye (k, 3) float64) -> (k, L) in [0, 1]: how much of each light of
the scene reaches each point (0 in its shadow)."""


@dataclass(frozen=True, eq=False)
class EyeMesh:
    """A mesh seen from a camera: world-space ``vertices`` (n, 3) float64, ``faces`` (m, 3)
    int64, unit ``world_normals`` (k, 3) float64 or None, ``normal_faces`` (m, 3) int64 (for
    each corner its row of the normals) or None when the normals are per vertex (k == n),
    and ``view`` (4, 4) the world -> eye matrix (a rigid motion, as gluLookAt's: normals
    turn with its upper 3 x 3).

    Eye space on demand, so only what is lit is transformed: ``points`` (n, 3) all rows
    (cached), ``points_at(rows)`` and ``normals_at(rows)`` (r, 3) some rows (column-major,
    as the lighting kernel likes them)."""

    vertices: np.ndarray
    faces: np.ndarray
    world_normals: np.ndarray | None = None
    normal_faces: np.ndarray | None = None
    view: np.ndarray = field(default_factory=lambda: np.eye(4))

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) the view's rotation: eye-space direction = rotation @ world direction."""
        return self.view[:3, :3]

    def points_at(self, rows: np.ndarray | None = None) -> np.ndarray:
        v = self.vertices if rows is None else np.take(self.vertices, rows, axis=0)
        return transform_rows(self.view, v.T, 3).T

    def normals_at(self, rows: np.ndarray | None = None) -> np.ndarray:
        nrm = self.world_normals
        v = nrm if rows is None else np.take(nrm, rows, axis=0)
        return transform_rows(self.view, v.T, 3, rotate_only=True).T

    @cached_property
    def points(self) -> np.ndarray:
        return np.ascontiguousarray(self.points_at())


RUN_POINTS = 2048
"""Points per material, on average, from which ``ShadingInputs.light`` lights a palette a
material at a time (below it, in per-point material arrays): the kernel's fixed cost per
call is worth about that many points (measured by ``benchmarks/objects.py``)."""


@dataclass(frozen=True, eq=False)
class ShadingInputs:
    """Everything a shader is given.

    - ``frags``: what the rasterizer saw (``Fragments``; ``frags.renderer`` is the memory
      and tuning to use);
    - ``mesh``: the mesh seen from the camera (``EyeMesh``);
    - ``lights``: the scene's lights in eye space (``EyeLights``);
    - ``material``, ``light_model``: the scene's ``[material]`` and ``[light_model]``;
    - ``render``: the scene's ``[render]`` table (``reflection``, ``interpolation``, ...);
    - ``shadow``: the lights' visibility (``Visibility``), or None: no shadows;
    - ``materials``: the front materials, a palette (default ``(material,)``);
      ``back_materials``: the back ones, as many (default: the front ones), used for the
      back side of faces under two-sided lighting (as GL_BACK); ``face_material`` (m,)
      int64 each face's row of the palettes, or None for row 0 everywhere;
      ``vertex_material`` (n,) int64 each vertex's row, given where no vertex is shared by
      faces of different rows (a world's objects; the caller vouches for it), or None;
    - ``vertex_colors`` (n, 3) RGB per mesh vertex in [0, 1] and ``color_material`` (the
      scene's ``[color_material]``, GL_COLOR_MATERIAL): the colour replaces the material
      terms it names on the sides it names, per point (``point_material``); both or none;
    """

    frags: Fragments
    mesh: EyeMesh
    lights: EyeLights
    material: Material
    light_model: LightModel
    render: RenderSpec
    shadow: Visibility | None = None
    materials: tuple[Material, ...] = ()
    back_materials: tuple[Material, ...] = ()
    face_material: np.ndarray | None = None
    vertex_material: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None
    color_material: ColorMaterial | None = None

    def __post_init__(self) -> None:
        front = tuple(self.materials) or (self.material,)
        back = tuple(self.back_materials) or front
        if len(back) != len(front):
            raise MeshlightError(
                f"ShadingInputs: {len(front)} front materials but {len(back)} back materials"
            )
        object.__setattr__(self, "materials", front)
        object.__setattr__(self, "back_materials", back)
        if self.face_material is not None:
            index = np.asarray(self.face_material)
            m = len(self.mesh.faces)
            if index.shape != (m,) or index.dtype.kind not in "iu":
                raise MeshlightError(
                    f"ShadingInputs: face_material must be ({m},) integers, got {index.shape} "
                    f"{index.dtype}"
                )
            index = index.astype(np.int64, copy=False)
            if m and _top_row(index) >= len(front):
                raise MeshlightError(
                    f"ShadingInputs: face_material rows must lie in [0, {len(front) - 1}]"
                )
            object.__setattr__(self, "face_material", index)
        if self.vertex_material is not None:
            rows = np.asarray(self.vertex_material)
            n = len(self.mesh.vertices)
            if self.face_material is None or rows.shape != (n,) or rows.dtype.kind not in "iu":
                raise MeshlightError(
                    f"ShadingInputs: vertex_material must be ({n},) integers, with "
                    f"face_material, got {rows.shape} {rows.dtype}"
                )
            object.__setattr__(self, "vertex_material", rows.astype(np.int64, copy=False))
        if (self.vertex_colors is None) != (self.color_material is None):
            raise MeshlightError(
                "ShadingInputs: vertex_colors and color_material go together (both or none)"
            )
        if self.vertex_colors is not None:
            colours = np.asarray(self.vertex_colors, dtype=np.float64)[:, :3]
            if colours.shape != (len(self.mesh.vertices), 3):
                raise MeshlightError(
                    f"ShadingInputs: vertex_colors must be ({len(self.mesh.vertices)}, 3), got "
                    f"{colours.shape}"
                )
            object.__setattr__(self, "vertex_colors", colours)

    @property
    def needs_points(self) -> bool:
        """Whether lighting depends on the points' positions at all (a local viewer or a
        light whose reach does), so the shaders compute eye-space positions only then."""
        return bool(self.light_model.local_viewer) or self.lights.use_points

    @cached_property
    def uniform_material(self) -> Material | None:
        """The one material every face shows on the sides it is lit from (front, and back
        under two-sided lighting), or None when faces differ: then the shaders pass each
        point's material (``surface_material`` of its ``palette_rows``)."""
        n = len(self.materials)
        if n == 1:
            used = self.materials + (self.back_materials if self.light_model.two_side else ())
            return used[0] if all(m == used[0] for m in used) else None
        # compared by their rows of the distinct materials (which palette lighting needs
        # anyway), not material by material
        key, table = self._palette_key
        faces = self.face_material
        if faces is not None and len(faces) and key[faces[0]] != key[faces[-1]]:
            # the first and the last face differ (a world's first and last objects, most
            # often): no bincount of every face's row (25 us at 20 k faces, every frame)
            return None
        rows = np.arange(n)
        if faces is not None:
            rows = np.flatnonzero(np.bincount(faces, minlength=n))
        if self.light_model.two_side:
            rows = np.concatenate([rows, rows + n])
        used = np.take(key, rows)
        return table[int(used[0])] if (used == used[0]).all() else None

    def palette_rows(self, faces: np.ndarray, back: np.ndarray | bool = False) -> np.ndarray:
        """(k,) rows of the palette ``materials + back_materials`` for points on ``faces``
        (k,) mesh faces, on their back side where ``back`` (k,) (or one bool for all) and
        the lighting is two-sided (one-sided lighting uses the front material on both
        sides, as OpenGL)."""
        faces = np.asarray(faces)
        if self.face_material is None:
            rows = np.zeros(faces.shape, dtype=np.int64)
        else:
            rows = np.take(self.face_material, faces)
        if self.light_model.two_side:
            rows = rows + len(self.materials) * np.asarray(back, dtype=np.int64)
        return rows

    @property
    def per_point_material(self) -> bool:
        """Whether points differ in material (several materials, or vertex colours through
        GL_COLOR_MATERIAL): then shaders give each point's ``point_material``."""
        return self.uniform_material is None or self.vertex_colors is not None

    def point_material(
        self, rows: np.ndarray, colours: np.ndarray | None = None
    ) -> SurfaceMaterial | np.ndarray:
        """The materials of k points with palette ``rows`` (k,) (``palette_rows``: material
        and side) and, under GL_COLOR_MATERIAL, their vertex colours ``colours`` (k, 3) in
        place of the terms ``color_material.mode`` names, on the sides its ``face`` names
        (one-sided lighting lights every point as a front). Without colours, the rows
        themselves, which ``light`` lights a material at a time or per point (its
        docstring)."""
        cm = self.color_material
        if cm is None or colours is None:
            return np.asarray(rows)
        m = self.surface_material(rows)
        colours = np.asarray(colours, dtype=np.float64)
        k = len(colours)
        applies = None  # every point
        if cm.face != "front_and_back":
            back = np.asarray(rows) >= len(self.materials)
            applies = back if cm.face == "back" else ~back
        for term in cm.terms:
            values = colours
            if applies is not None:
                values = np.where(
                    applies[:, None], colours, np.broadcast_to(getattr(m, term), (k, 3))
                )
            m = m.with_term(term, values)
        return m

    def surface_material(self, rows: np.ndarray) -> SurfaceMaterial:
        """The materials (``SurfaceMaterial``) of points with palette ``rows`` (k,)
        (``palette_rows``)."""
        return SurfaceMaterial.gather(self.materials + self.back_materials, rows)

    def light(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        visibility: np.ndarray | None = None,
        material: SurfaceMaterial | MaterialRuns | np.ndarray | None = None,
        separate_specular: bool = False,
    ) -> np.ndarray:
        """The scene's lighting (``lighting.light``: its lights, light model and reflection)
        of k points with unit normals (k, 3), eye space, in ``material`` (k points' own, or
        their (k,) ``palette_rows``, or their ``MaterialRuns`` (``pixel_runs``), or None:
        the ``uniform_material``): colours (k, 3);
        ``visibility`` (k, L) of each light (None: all lit). ``separate_specular``: (k, 6),
        the primary colour and the specular secondary colour side by side, each clamped
        (GL_SEPARATE_SPECULAR_COLOR).

        Palette rows: many points per material are lit a material at a time, in runs of
        points in the one material each shares (``MaterialRuns``: the kernel's cheapest
        form); few (vertices, faces) with each point's row of the palette
        (``MaterialIndex``), where the runs' fixed costs (a sort, a hundred small array
        operations per material) would be more than a gather of each coefficient costs."""
        if material is None:
            material = self.uniform_material or self.material
        elif isinstance(material, np.ndarray):
            return self._light_by_row(
                points, normals, visibility, material, separate_specular=separate_specular
            )
        out = light(
            points,
            normals,
            self.lights,
            material,
            self.light_model,
            self.render.reflection,
            visibility,
            separate_specular=separate_specular,
            chunk=self.frags.renderer.tuning.light_chunk,
            empty=self.frags.renderer.empty,
        )
        return np.concatenate(out, axis=1) if separate_specular else out

    @cached_property
    def _palette_key(self) -> tuple[np.ndarray, tuple[Material, ...]]:
        """Each row of the palette ``materials + back_materials`` as a row of its distinct
        materials (uint16, numbered in order of first use, read-only) and those materials
        (``_palette``)."""
        # (by the palettes' identity when they are a recent call's: a world hands over the
        # same tuples every frame, ``World.palettes``, so their materials are not hashed)
        key = _PALETTES.get(self.materials, self.back_materials)
        if key is None:
            key = _palette(self.materials + self.back_materials)
            _PALETTES.put(self.materials, self.back_materials, key)
        return key

    @cached_property
    def pixel_runs(self) -> MaterialRuns | None:
        """The covered pixels, in the rasterizer's order, as runs of one material (its
        passes go triangle by triangle and an object's faces are contiguous, so they come
        in few runs), so that a shader lighting every pixel (Phong) lights them in one
        kernel call a block at a time, the terms that differ repeated run by run: no
        gather, no per-pixel material arrays and no reordering. None when the pixels
        share one material, or the materials are per vertex (GL_COLOR_MATERIAL)."""
        if not self.per_point_material or self.vertex_colors is not None:
            return None
        frags = self.frags
        key, table = self._palette_key
        if self.light_model.two_side or self.face_material is None:
            tri_key = np.take(key, self.palette_rows(frags.tri_face, frags.tri_back))
        else:  # (one gather of the faces' keys, not of their rows and then the rows' keys)
            tri_key = _face_keys(self.face_material, key).take(frags.tri_face)
        counts, rows = frags.key_runs(tri_key)
        # the scene materials (hashable: the kernel's per-palette caches hash 16 in 8 us),
        # not SurfaceMaterials (each checked for writeable arrays first: 50 us)
        return MaterialRuns(table, counts, rows)

    def _light_by_row(self, points, normals, visibility, rows, **options) -> np.ndarray:
        """``light`` of points with palette ``rows`` (k,): the points in order of material
        (sorted unless they are: a radix sort of small integers), lit in their
        ``MaterialRuns``, the colours put back in the points' order."""
        merged, table = self._palette_key
        key = np.take(merged, rows)
        counts = np.bincount(key, minlength=len(table))
        used = np.count_nonzero(counts)
        if used <= 1:
            one = table[int(np.argmax(counts))]
            return self.light(points, normals, visibility, one, **options)
        if len(key) < RUN_POINTS * used:
            material = MaterialIndex.of(table, key)
            return self.light(points, normals, visibility, material, **options)
        runs = MaterialRuns(table, counts)
        if bool((key[1:] >= key[:-1]).all()):
            return self.light(points, normals, visibility, runs, **options)
        order = np.argsort(key, kind="stable")
        if not self.needs_points:  # the kernel ignores the positions: a view of one point
            pts = np.broadcast_to(np.zeros(3, np.result_type(points, np.float32)), (len(key), 3))
        else:
            pts = np.take(np.asarray(points).T, order, axis=1).T  # one gather per row
        nrm = np.take(np.asarray(normals).T, order, axis=1).T
        vis = None if visibility is None else np.take(visibility, order, axis=0)
        lit = self.light(pts, nrm, vis, runs, **options)
        back = np.empty_like(order)  # the inverse permutation: a gather is cheaper than
        back[order] = np.arange(len(order))  # scattering every channel
        return np.take(lit.T, back, axis=1).T  # column-major, as the kernel's

    @property
    def separate_specular(self) -> bool:
        """Whether the specular term is a secondary colour (``light_model.color_control``
        GL_SEPARATE_SPECULAR_COLOR). Only Gouraud shading shows it: flat and Phong add the
        two clamped colours where they are computed, which is the single colour again
        (every term is >= 0, so clamp(clamp(a) + clamp(b)) = clamp(a + b))."""
        return self.light_model.color_control == "separate_specular_color"

    @cached_property
    def pixel_visibility(self) -> np.ndarray | None:
        """(P, L) each light's visibility at every covered pixel's surface point (eye-space
        positions interpolated perspective-correct), or None without ``shadow``."""
        if self.shadow is None:
            return None
        return self.shadow(self._pixel_points)

    @cached_property
    def _pixel_points(self) -> np.ndarray:
        """(P, 3) float64 column-major: every covered pixel's eye-space surface point (for
        the shadow lookups only: in threads from ``Tuning.threaded_lookups`` pixels)."""
        table = np.ascontiguousarray(self.mesh.points.T)
        frags = self.frags
        big = len(frags.pixels) >= frags.renderer.tuning.threaded_lookups
        return at_pixels(frags, table, frags.tri_corners, "perspective", np.float64, big)

    def lit_pixel_visibility(self, normals: np.ndarray) -> np.ndarray | None:
        """``pixel_visibility`` for a shader lighting every pixel with its own unit normal,
        ``normals`` (3, P) (channel-major, as given to the lighting: negated on the back side
        under two-sided lighting), looked up only at the pixels some light can reach: a
        pixel facing away from every light (``facing_away``) gets 1 without a lookup. That
        gives the same colours: facing away, a light adds its ambient term alone
        (``lighting._light_block``: n . l clamped and the specular f_i are 0, and the
        visibility only multiplies them). Only when at least ``MIN_SKIPPED`` of the pixels
        face away: the gather of the others' points and the scatter of their visibility
        cost about what fewer lookups save below that. The share is first estimated on
        every ``FACING_SAMPLE``-th pixel, so that a frame that looks every pixel up does
        not pay for the whole test (the choice only changes the speed)."""
        if self.shadow is None:
            return None
        sample = facing_away(normals[:, ::FACING_SAMPLE], self.lights)
        if sample is None or np.count_nonzero(sample) < MIN_SKIPPED * len(sample):
            return self.pixel_visibility
        away = facing_away(normals, self.lights)
        look = np.flatnonzero(~away)
        out = np.ones((len(away), len(self.lights)))
        if len(look):
            pts = np.take(self._pixel_points.T, look, axis=1).T  # one gather per channel
            out[look] = self.shadow(pts)
        return out

    def light_split(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        material: SurfaceMaterial | None = None,
        separate_specular: bool = False,
    ) -> np.ndarray:
        """(L + 1, k, 3): the ambient-only colours A of k points (every light in shadow),
        then each light's lit increment C_i - C_{i-1} (C_i: lights 0 .. i unshadowed), for
        shaders that light before they know the visibility (see the module docstring);
        ``material`` as ``light`` takes it. ``separate_specular``: (L + 1, k, 6), the
        primary and the secondary (specular) colour split alike, side by side."""
        k, n = len(points), len(self.lights)
        vis = np.zeros((k, n), dtype=np.result_type(normals, np.float32))
        out = np.empty((n + 1, k, 6 if separate_specular else 3), dtype=vis.dtype)
        out[0] = previous = self.light(points, normals, vis, material, separate_specular)
        for i in range(n):
            vis[:, i] = 1.0
            current = self.light(points, normals, vis, material, separate_specular)
            np.subtract(current, previous, out=out[i + 1])
            previous = current
        return out

    def combine(self, split: np.ndarray) -> np.ndarray:
        """Per-pixel split colours (L + 1, P, 3) (``light_split`` interpolated) and
        ``pixel_visibility`` -> colours (P, 3): A + sum_i v_i (C_i - C_{i-1}), clamped.
        (L + 1, P, 6) split primary and secondary colours: each combined and clamped, then
        added and clamped (GL_SEPARATE_SPECULAR_COLOR)."""
        vis = self.pixel_visibility
        out = np.array(split[0])
        for i in range(len(split) - 1):
            out += vis[:, i : i + 1].astype(out.dtype) * split[i + 1]
        np.clip(out, 0.0, 1.0, out=out)
        if out.shape[1] == 6:
            out = np.add(out[:, :3], out[:, 3:])
            np.clip(out, 0.0, 1.0, out=out)
        return out


@functools.lru_cache(maxsize=64)
def _palette(palette: tuple[Material, ...]) -> tuple[np.ndarray, tuple[Material, ...]]:
    """The rows of ``palette`` as rows of its distinct materials ((n,) uint16, numbered in
    order of first use, read-only) and those materials: made once per palette (a world's
    palettes are the same every frame)."""
    distinct: dict[Material, int] = {}
    key = np.array([distinct.setdefault(m, len(distinct)) for m in palette], np.uint16)
    key.flags.writeable = False
    return key, tuple(distinct)


_PALETTES = IdentityMemo()  # (front, back) palettes -> their ``_palette``


def _top_row(rows: np.ndarray) -> int:
    """``unsigned_max`` of ``rows`` (k,) int64 (negative rows are huge), kept for ``frozen``
    rows (a world's face objects: the same array every frame)."""
    top = _TOP_ROWS.get(rows)
    if top is None or not frozen(rows):
        top = unsigned_max(rows)
        if frozen(rows):
            _TOP_ROWS.put(rows, top)
    return top


def _face_keys(face_material: np.ndarray, key: np.ndarray) -> np.ndarray:
    """(m,) each face's row of the distinct materials, ``key`` (``_palette``) of its
    ``face_material`` row (its front material), kept for ``frozen`` rows."""
    faces = _FACE_KEYS.get(face_material, key)
    if faces is None or not frozen(face_material):
        faces = key.take(face_material)
        if frozen(face_material):
            faces.flags.writeable = False
            _FACE_KEYS.put(face_material, key, faces)
    return faces


_TOP_ROWS = IdentityMemo(weak=True)  # frozen face rows -> their largest
_FACE_KEYS = IdentityMemo(weak=True)  # (frozen face rows, a palette's key) -> ``_face_keys``


MIN_SKIPPED = 0.05
"""The share of pixels facing away from every light from which ``lit_pixel_visibility``
leaves them out of the lookups: at 2% the gather and scatter about cancel what the fewer
lookups save, at 93% a map 2048 frame takes 0.69x the CPU (``benchmarks/shadows.py --skip``)."""

FACING_SAMPLE = 16
"""``lit_pixel_visibility`` estimates the share of pixels facing away on every this-th one:
the whole test took 0.85 ms of a map 2048 frame that then looked every pixel up (2 % face
away), the estimate 0.06 ms."""

FACING_MARGIN = 1e-3
"""n . l below -FACING_MARGIN (unit vectors) is facing away from a light for sure: far past
the rounding of the lighting kernel's own n . l (float32: about 1e-7), whose sign decides."""


def facing_away(normals: np.ndarray, lights: EyeLights) -> np.ndarray | None:
    """(P,) bool: where unit ``normals`` (3, P) (eye space) face away from every one of
    ``lights`` by more than ``FACING_MARGIN``; None when a light is not directional (a
    positional light's direction differs from point to point: not tested, every point is
    taken to face it)."""
    if len(lights) == 0 or any(li.kind != "directional" for li in lights):
        return None
    away = np.ones(normals.shape[1], dtype=bool)
    for li in lights:
        d = li.direction
        n_dot_l = normals[0] * d[0] + normals[1] * d[1] + normals[2] * d[2]
        away &= n_dot_l < -FACING_MARGIN
    return away


Shader = Callable[[ShadingInputs], np.ndarray]
"""shade(inputs) -> (P, 3) colours in [0, 1], in the order of ``inputs.frags.pixels``."""
