"""The Whitted ray tracer: ``render.method = "raytrace"``, a ``World`` in, an ``Image`` out.

Rays are traced in world space through the world's Embree BVH (``World.ray_scene``,
built once per world and reused by every frame); hit points and normals are moved to eye
space (the camera's view, a rigid motion) for the lighting kernel, as the rasterizer does.

- Primary rays leave the eye through the s x s samples of every pixel at the positions the
  rasterizer samples (``CameraMatrices.pixel_rays``), clipped to the near and far planes
  (distances of constant eye depth, as the rasterizer's clipping).
- At every hit the local colour is ``lighting.light``, the rasterizer's kernel, at the hit
  point with the normals interpolated (Phong), the object's material (vertex colours
  interpolated in place of the terms ``[color_material]`` names; its back material,
  and the flipped normal, on back faces with two-sided lighting; one-sided lighting lights
  back faces with the front normal, as OpenGL does), and a (k, L) visibility from one
  shadow ray per point and light (``EyeLight.towards``: to a point, spot or area-light
  sample, or to infinity for a directional light): a light hidden from the point gives
  only its ambient term. Shadow rays are cast only where the light could add something
  (n . l > 0 with the lighting normal).
- A material of reflectivity r and transparency t shows (1 - r - t) local + r mirror +
  t refracted; the mirror ray reflects about the shading normal, the refracted ray bends by
  Snell's law (index 1 outside, ``ior`` inside: entering through a front face, leaving
  through a back face), with total internal reflection past the critical angle (its share
  joins the mirror ray's). Local colours are clamped to [0, 1] (OpenGL's clamp), and so is
  each pixel's sum.
- Rays are traced in wavefronts, one per bounce: all hits of a depth are shaded together
  (in chunks of ``_HIT_CHUNK`` hits, on threads) and spawn the next depth's rays (no
  loop over pixels or rays). ``render.max_depth``
  bounces are followed; rays beyond add nothing. A secondary ray leaving the scene sees the
  background colour.
- Area lights: each hit samples the strata of every area light at its own random place
  (``Surface.jitter``, a randomly shifted grid from ``seed``): umbra, penumbra, and noise
  that falls with ``lights[i].area.samples``.
- Secondary and shadow rays start off the surface by ``OFFSET`` (1 + the largest
  coordinate of the scene and eye, the eye's counted up to ``FAR_ORIGIN`` + 1 scene sizes
  beyond) along the face's geometric normal, on the side they leave to (as Mitsuba's
  ``spawn_ray``), so a surface never shadows or reflects itself by rounding.

Every object casts shadows (glass too). Both sides of every face can be hit
(``render.cull_backfaces`` only drives the rasterizer). Fog applies to each sample's colour
at its first hit's |z_eye|. Sub-pixel coverage, supersampling and the background blend are
the rasterizer's (``Image.mask`` the covered fraction of each pixel's samples).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from ..camera import CameraMatrices, transform_rows
from ..errors import MeshlightError
from ..scene import Material, Scene
from .fog import apply_fog
from .image import Image
from .lighting import light
from .lights import EyeLights, eye_space_lights, rowdot
from .materials import SurfaceMaterial
from .raycast import FAR_ORIGIN, RayScene
from .tuning import available_cores
from .world import World

_THREADS = min(4, available_cores())
# Hits shaded per chunk: a chunk's temporaries (~50 arrays of up to 16 k x 3) stay in the
# cache and are served from the heap again and again, where whole-wavefront arrays were
# page-faulted in afresh every frame (12 k faults, a quarter of a 512 x 512 frame).
_HIT_CHUNK = 1 << 14

OFFSET = 1e-4
"""Secondary and shadow rays start OFFSET (1 + R) off the surface, R the largest coordinate
of the scene and of the eye, the eye's counted at most ``raycast.FAR_ORIGIN`` + 1 scene
sizes beyond the scene's (2 R below R = 1: a scene in millimetres is not shadowed from a
tenth of its size away): above Embree's float32 resolution there, far below a pixel."""


def render_raytrace(
    scene: Scene,
    world: World,
    timings: dict[str, float] | None = None,
    *,
    shadows: bool = True,
    seed: int = 0,
) -> Image:
    """Ray-trace ``world`` as ``scene`` describes it (camera, image, lights, light model,
    reflection, ``render.max_depth``, fog) to an ``Image`` (see the module doc).

    world: the objects (``World``; ``World.of(mesh)`` for one mesh with the scene's
    material). shadows: False lights every hit by every light (no shadow rays: the local
    lighting of the rasterizer, for comparisons). seed: the area lights' sampling.
    timings: seconds per stage are recorded (also ``Image.timings``; together they cover
    the call): "build" (lights and materials, the camera rays; the BVH and per-face tables
    on a world's first frame), "trace" (the nearest-hit queries) and "shade" (shadow rays,
    lighting, composition).
    Needs Intel Embree (``pip install "meshlight[ray]"``).
    """
    if not isinstance(world, World):
        raise MeshlightError(f"render_raytrace: world must be a World, got {type(world).__name__}")
    if scene.render.shading != "phong":
        raise MeshlightError(
            f'{scene.source or "<scene>"}: render.shading: is "{scene.render.shading}"; the '
            'ray tracer lights every hit with the interpolated normal: set "phong"'
        )
    timings = {} if timings is None else timings
    t0 = time.perf_counter()
    tracer = _Tracer(scene, world, shadows, seed, timings)
    _add(timings, "build", time.perf_counter() - t0)
    return tracer.render()


@dataclass(frozen=True)
class _Surfaces:
    """Per object: front and back material (back faces use the back one under two-sided
    lighting only, as OpenGL), and r, t, ior of each (arrays (objects, 2), column 0 front,
    1 back); ``distinct`` the different materials and ``material_index`` (objects * 2,)
    which of them object i's side b (row 2 i + b) has."""

    materials: tuple[tuple[Material, Material], ...]
    reflectivity: np.ndarray
    transparency: np.ndarray
    ior: np.ndarray
    distinct: tuple[Material, ...]
    material_index: np.ndarray

    @property
    def secondary(self) -> bool:
        """Whether any material mirrors or refracts (else no hit spawns a ray)."""
        return bool(self.reflectivity.any() or self.transparency.any())

    @classmethod
    def of(cls, scene: Scene, world: World) -> _Surfaces:
        mats = []
        for o in world.objects:
            if o.material is None:  # the scene's, and its [back_material] if it has one
                front = scene.material
                back = scene.back_material or front
            else:
                front, back = o.material, o.material
            mats.append((front, o.back_material or back))
        table = [[(m.reflectivity, m.transparency, m.ior) for m in pair] for pair in mats]
        a = np.array(table, dtype=np.float64)  # (objects, 2, 3)
        distinct = tuple(dict.fromkeys(m for pair in mats for m in pair))
        index = np.array([distinct.index(m) for pair in mats for m in pair], dtype=np.int64)
        return cls(tuple(mats), a[:, :, 0], a[:, :, 1], a[:, :, 2], distinct, index)


@dataclass(frozen=True, eq=False)
class _FaceTables:
    """What the tracer looks up per face hit, for all objects' faces in order (the merged
    world's), laid out for gathers into the tracer's column-major arrays: ``face_normals``
    (m, 3) column-major float64 unit (b - a) x (c - a), ``corner_normals`` (3 corners, 3,
    m) float32 the corners' normals (the face normal where some object has none),
    ``corner_colours`` (3 corners, 3, m) float32 RGB or None without vertex colours on
    every object. Float32, as the rasterizer interpolates normals and colours. ``bounds`` the
    vertices' (min (3,), max (3,)) and ``extent`` their largest |coordinate| (world units;
    zeros without vertices)."""

    face_normals: np.ndarray
    corner_normals: np.ndarray
    corner_colours: np.ndarray | None
    bounds: tuple[np.ndarray, np.ndarray]
    extent: float

    @classmethod
    def of(cls, world: World) -> _FaceTables:
        """The world's tables: made on its first frame and kept with it (a world is
        immutable, as its ``ray_scene``), so a frame pays no per-face work; Mitsuba's
        scene load does the same once."""
        tables = _FACE_TABLES.get(world)
        if tables is None:
            tables = _FACE_TABLES[world] = cls._made(world.merged.mesh)
        return tables

    @classmethod
    def _made(cls, mesh) -> _FaceTables:
        a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        with np.errstate(invalid="ignore", divide="ignore"):
            face_normals = n / np.linalg.norm(n, axis=1, keepdims=True)
        if mesh.normals is None:  # some object has none: face normals for all
            corners = np.repeat(face_normals[:, None].astype(np.float32), 3, axis=1)
        else:
            corners = mesh.normals[mesh.corner_normal_index()].astype(np.float32)
        corners = np.ascontiguousarray(corners.transpose(1, 2, 0))
        colours = None
        if mesh.colors is not None:
            colours = mesh.colors[mesh.faces, :3].astype(np.float32).transpose(1, 2, 0)
            colours = np.ascontiguousarray(colours)
        face_normals = np.asfortranarray(face_normals)
        V = mesh.vertices
        bounds = (V.min(axis=0), V.max(axis=0)) if len(V) else (np.zeros(3), np.zeros(3))
        extent = float(np.abs(V).max()) if len(V) else 0.0
        return cls(face_normals, corners, colours, bounds, extent)


_FACE_TABLES: WeakKeyDictionary[World, _FaceTables] = WeakKeyDictionary()


class _Tracer:
    """One frame: the world's BVH, lights, materials, and the wavefront loop. Rays are
    traced in world space; hit points and normals go to eye space for the kernel."""

    def __init__(self, scene: Scene, world: World, shadows: bool, seed: int, timings) -> None:
        self.scene = scene
        self.timings = timings
        im = scene.image
        self.camera = CameraMatrices.from_camera(scene.camera, im.width, im.height)
        self.rotation = self.camera.view[:3, :3]
        self.rays: RayScene = world.ray_scene
        self.face_offset = world.merged.face_offset
        tables = _FaceTables.of(world)
        self.face_normals = tables.face_normals
        self.corner_normals = tables.corner_normals
        self.corner_colours = None
        if scene.color_material is not None:
            if tables.corner_colours is None:
                raise MeshlightError(
                    f"{scene.source or '<scene>'}: color_material: needs vertex colours on "
                    "every object's mesh; give mesh.path a PLY or OBJ with colours, or leave "
                    "[color_material] out"
                )
            self.corner_colours = tables.corner_colours
        self.bounds = tables.bounds
        extent = tables.extent
        # the eye counts as far as Embree's rays start from it: a ray from farther than
        # FAR_ORIGIN scene sizes starts near the scene (raycast), so a telephoto view from
        # 1e5 away needs no offset of 10 units (which lifted every shadow ray past the scene)
        size = float((self.bounds[1] - self.bounds[0]).max())
        eye = float(np.abs(self.camera.eye_position).max())
        reach = max(extent, min(eye, extent + (FAR_ORIGIN + 1.0) * size))
        self.eps = OFFSET * (min(reach, 1.0) + reach)  # (1 + reach from 1 up, as it was)
        self.lights: EyeLights = eye_space_lights(scene.lights, self.camera.view)
        self.world_lights = self.lights.moved(np.linalg.inv(self.camera.view))
        self.surfaces = _Surfaces.of(scene, world)
        self.shadows = shadows and len(self.lights) > 0
        self.rng = np.random.default_rng(seed)
        self.has_area = "area" in self.lights.kind
        self.background = np.asarray(im.background[:3], dtype=np.float64)

    def _time(self, stage: str, t0: float) -> float:
        t1 = time.perf_counter()
        _add(self.timings, stage, t1 - t0)
        return t1

    def render(self) -> Image:
        scene = self.scene
        im = scene.image
        s = im.samples
        W, H = im.width, im.height
        t0 = time.perf_counter()
        eye, d = self.camera.pixel_rays(s)
        d = d.reshape(-1, 3)
        n = len(d)
        t_min, t_max = self._clip(d)
        # every covered sample's row is written by the primary wave (and added to by the
        # later ones), every other one is the background at the end: no zeros needed
        colour = np.empty((n, 3))
        covered = np.zeros(n, dtype=bool)
        self._time("build", t0)
        depth_z = None
        origins = eye[None, :]
        weight = None  # (k, 3) what each ray's colour counts for; None: 1 (primary rays)
        sample = None  # (k,) the sample of each ray; None: ray i is sample i
        for depth in range(scene.render.max_depth + 1):
            t0 = time.perf_counter()
            hits = self.rays.intersect(origins, d, t_min, t_max)
            t0 = self._time("trace", t0)
            hit = hits.hit
            if depth == 0:
                covered = hit
            elif not hit.all():  # secondary rays leaving the scene see the background
                miss = ~hit
                _scatter(colour, sample[miss], weight[miss] * self.background)
            rows = np.flatnonzero(hit)
            if not len(rows):
                break
            w_hit = None if weight is None else weight[rows]
            go_on = depth < scene.render.max_depth
            if sample is None:  # primary rays: each is its own sample, of weight 1
                _, spawn, z = self._wave(hits, rows, origins, d, go_on, into=colour)
            else:
                local, spawn, z = self._wave(hits, rows, origins, d, go_on)
                _scatter(colour, sample[rows], local * w_hit)
            if depth == 0:
                depth_z = z
            t0 = self._time("shade", t0)
            if spawn is None:
                break
            origins, d, w_new, parent, _ = spawn
            weight = w_new if w_hit is None else w_new * w_hit[parent]
            sample = rows[parent] if sample is None else sample[rows][parent]
            t_min, t_max = 0.0, np.inf
        t0 = time.perf_counter()
        rgb, mask = self._compose(colour, covered, depth_z, W, H, s)
        self._time("shade", t0)
        return Image(rgb=rgb, mask=mask, timings=self.timings)

    def _clip(self, d: np.ndarray):
        """(t_min, t_max) of the primary rays d (n, 3): near <= -z_eye <= far, as the
        rasterizer clips (the distance along a unit ray is depth / -d_z in eye space);
        0 and inf when the whole world lies between the planes."""
        cam = self.scene.camera
        lo, hi = self.bounds
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])  # fmt: skip
        depth = -self.camera.to_eye(corners)[:, 2]
        if depth.min() > cam.near and depth.max() < cam.far:
            return 0.0, np.inf
        z = self.rotation[2]
        inv_depth = d[:, 0] * -z[0]
        inv_depth -= d[:, 1] * z[1]
        inv_depth -= d[:, 2] * z[2]
        np.reciprocal(inv_depth, out=inv_depth)
        return cam.near * inv_depth, cam.far * inv_depth

    # -- one wavefront's hits --------------------------------------------------------------

    def _wave(self, hits, rows: np.ndarray, origins, d, go_on: bool, into=None):
        """``_shade`` the hits of rays ``rows`` (of ``hits``, ``origins`` (1 or n, 3) and
        ``d`` (n, 3)) in chunks of ``_HIT_CHUNK``, on threads when there are several (NumPy
        and Embree release the GIL; each hit's colour is its own, so any split gives the
        same bits), joined back in the order of ``rows``. into: None, or (n, 3) where each
        chunk writes its local colours itself (row i for ray i; the wave's local colours
        are then None): the write runs on the threads, not after them."""
        jitter = self.rng.random((len(rows), 2)) if self.has_area else None

        def chunk(sl: slice):
            r = rows[sl]
            sub = _subset(hits, r)
            d_hit = _rows(d, r)
            o_hit = origins[0] if len(origins) == 1 else _rows(origins, r)
            p = o_hit + sub.distance[:, None] * d_hit  # world hit points
            jit = None if jitter is None else jitter[sl]
            local, spawn, z = self._shade(sub, p, d_hit, jit, go_on)
            if into is None:
                return local, spawn, z
            into[r] = local
            return None, spawn, z

        k = len(rows)
        # equal chunks of at most _HIT_CHUNK, as many as a multiple of the threads: no
        # thread is left with a last chunk alone while the others idle
        count = -(-k // _HIT_CHUNK)
        count = -(-count // _THREADS) * _THREADS if count > 1 else 1
        step = -(-k // count)
        slices = [slice(a, min(a + step, k)) for a in range(0, k, step)]
        if len(slices) == 1 or _THREADS == 1:
            parts = [chunk(sl) for sl in slices]
        else:
            with ThreadPoolExecutor(min(_THREADS, len(slices))) as pool:
                parts = list(pool.map(chunk, slices))
        if len(parts) == 1:
            return parts[0]
        local = None if into is not None else np.concatenate([q[0] for q in parts])
        z = None if parts[0][2] is None else np.concatenate([q[2] for q in parts])
        spawned = [(q[1], sl.start) for q, sl in zip(parts, slices, strict=True) if q[1]]
        if not spawned:
            return local, None, z
        parent = np.concatenate([q[3] + start for q, start in spawned])
        kind = np.concatenate([q[4] for q, _ in spawned])
        order = np.lexsort((parent, kind))  # as one call orders them: mirrors, then glass
        spawn = tuple(np.concatenate([q[i] for q, _ in spawned])[order] for i in range(3))
        return local, (*spawn, parent[order], kind[order]), z

    def _shade(self, hits, p: np.ndarray, d: np.ndarray, jitter, go_on: bool):
        """Local colours x (1 - r - t) (k, 3) of the hits (world points p, ray directions
        d, area-light jitter (k, 2) or None), the next rays: None or (origins (j, 3), unit
        directions (j, 3), weights (j, 3), parent row (j,) in the hits, kind (j,) 0 mirror
        1 refracted), the mirror rays first, then the refracted ones, each by parent; and
        the hits' |z_eye| (k,).

        Per-hit (k, 3) arrays are column-major (``_rows``; p and d as given): a column
        such as n[:, 0] is then contiguous, and the row-wise products, dots and gathers
        run 2-4x faster than on rows of 3 (the same operations, so the same bits)."""
        scene = self.scene
        face = self.face_offset[hits.object] + hits.face
        w = hits.barycentric.astype(np.float32)
        n_s = _interpolate(self.corner_normals, face, w)
        n_s /= np.sqrt(rowdot(n_s, n_s))[:, None]
        n_g = _rows(self.face_normals, face)
        front = rowdot(d, n_g) < 0.0
        two_side = scene.light_model.two_side
        n_light = n_s * np.where(front, 1.0, -1.0)[:, None] if two_side else n_s
        # eye space, column-major float32 (k, 3), as the rasterizer lights: rows of the
        # transposed transform
        p_eye = transform_rows(self.camera.view, p.T, 3).astype(np.float32).T
        n_eye = transform_rows(self.camera.view, n_light.T, 3, rotate_only=True)
        n_eye = n_eye.astype(np.float32).T
        visibility = None
        if self.shadows:
            visibility = self._visibility(p, n_light, n_g, jitter)
        obj = hits.object
        back = (~front & two_side).astype(np.int64)  # GL's back material under two_side only
        out = np.empty((len(p), 3))
        colours = None
        if self.corner_colours is not None:  # GL_COLOR_MATERIAL: interpolated, as Phong's
            colours = _interpolate(self.corner_colours, face, w)
        for m, rows in self._groups(obj, back):
            if colours is not None:
                side = back if rows is None else back[rows]
                m = self._coloured(m, colours if rows is None else colours[rows], side)
            if rows is None:  # one material for every hit: no gathers
                out[:] = light(
                    p_eye, n_eye, self.lights, m, scene.light_model, scene.render.reflection,
                    visibility=visibility, jitter=jitter,
                )  # fmt: skip
                continue
            out[rows] = light(
                p_eye[rows], n_eye[rows], self.lights, m, scene.light_model,
                scene.render.reflection,
                visibility=None if visibility is None else visibility[rows],
                jitter=None if jitter is None else jitter[rows],
            )  # fmt: skip
        z = np.abs(p_eye[:, 2], dtype=np.float64) if scene.fog is not None else None
        if self.surfaces.secondary:  # some material mirrors or refracts
            r = self.surfaces.reflectivity[obj, back]
            t = self.surfaces.transparency[obj, back]
            if r.any() or t.any():
                out *= (1.0 - r - t)[:, None]
                if go_on:
                    return out, self._spawn(p, d, n_s, n_g, front, r, t, hits, back), z
        return out, None, z

    def _coloured(self, m: Material, colours: np.ndarray, back: np.ndarray) -> SurfaceMaterial:
        """``m`` with the vertex colours (k, 3) in place of the terms ``[color_material]``
        names, on the sides its ``face`` names (back: (k,) 1 where the back material
        lights the point; one-sided lighting lights every point as a front), as the
        rasterizer's ``ShadingInputs.point_material``."""
        cm = self.scene.color_material
        surface = SurfaceMaterial.of(m)
        colours = colours.astype(np.float64)
        applies = None if cm.face == "front_and_back" else (back == (cm.face == "back"))
        for term in cm.terms:
            values = colours
            if applies is not None:
                values = np.where(applies[:, None], colours, getattr(surface, term))
            surface = surface.with_term(term, values)
        return surface

    def _groups(self, obj: np.ndarray, back: np.ndarray):
        """(material, rows) for each distinct material among the hits (object and side);
        rows None when one material lights them all."""
        if len(self.surfaces.distinct) == 1:
            return [(self.surfaces.distinct[0], None)]
        kinds = self.surfaces.material_index[obj * 2 + back]
        present = np.unique(kinds)
        if len(present) == 1:
            return [(self.surfaces.distinct[int(present[0])], None)]
        return [(self.surfaces.distinct[int(i)], np.flatnonzero(kinds == i)) for i in present]

    def _visibility(self, p, n_light, n_g, jitter) -> np.ndarray:
        """(k, L) 1.0 where light i reaches hit j (or could add nothing), 0.0 where hidden:
        every light's shadow rays in one occlusion query, in world space (the lights moved
        back there: ``EyeLights.moved``). Only the rays that could matter are cast: where
        the light could add nothing (n . l <= 0) or lies within the offsets (a ray of no
        length) the light counts as visible (half the sphere faces away from its light:
        half its rays are saved, and the kernel gives those points ambient light alone
        either way)."""
        k, L = len(p), len(self.world_lights)
        visible = np.ones((L, k), dtype=np.float32)
        cast, origins, directions, far = [], [], [], []
        for i, li in enumerate(self.world_lights):
            vec, length = li.towards(p, jitter)
            length -= 2.0 * self.eps  # the origin moves off by eps, and so does the light
            rows = np.flatnonzero((rowdot(n_light, vec) > 0.0) & (length > 0.0))
            vec, n = _rows(vec, rows), _rows(n_g, rows)
            side = rowdot(n, vec) >= 0.0
            origins.append(_rows(p, rows) + n * np.where(side, self.eps, -self.eps)[:, None])
            directions.append(vec)
            far.append(length[rows])
            cast.append(rows + i * k)
        rows = _cat(cast)
        if len(rows):
            hidden = self.rays.occluded(_cat(origins), _cat(directions), 0.0, _cat(far))
            visible.reshape(-1)[rows] = ~hidden
        return visible.T

    def _spawn(self, p, d, n_s, n_g, front, r, t, hits, back):
        """The mirror and refracted rays of the hits with r > 0 or t > 0 (see ``_shade``)."""
        # the shading normal turned to the side the ray came from
        n = n_s * np.where(rowdot(d, n_s) < 0.0, 1.0, -1.0)[:, None]
        cos_i = -rowdot(d, n)
        mirror_share = r.copy()
        glass = np.flatnonzero(t > 0.0)
        refracted = None
        if len(glass):
            ior = self.surfaces.ior[hits.object[glass], back[glass]]
            eta = np.where(front[glass], 1.0 / ior, ior)  # n1 / n2: entering a front face
            c = cos_i[glass]
            sin2 = eta * eta * np.maximum(1.0 - c * c, 0.0)
            tir = sin2 > 1.0
            mirror_share[glass[tir]] += t[glass[tir]]  # total internal reflection
            ok = ~tir
            g = glass[ok]
            e = eta[ok]
            cos_t = np.sqrt(1.0 - sin2[ok])
            T = e[:, None] * d[g] + (e * c[ok] - cos_t)[:, None] * n[g]
            T /= np.linalg.norm(T, axis=1, keepdims=True)
            refracted = (g, T, t[g])
        mirrors = np.flatnonzero(mirror_share > 0.0)
        R = d[mirrors] + 2.0 * cos_i[mirrors, None] * n[mirrors]
        parts = [(mirrors, R, mirror_share[mirrors])]
        if refracted is not None:
            parts.append(refracted)
        parent = np.concatenate([q[0] for q in parts])
        if not len(parent):
            return None
        kind = np.repeat(np.arange(len(parts), dtype=np.int8), [len(q[0]) for q in parts])
        directions = np.concatenate([q[1] for q in parts])
        shares = np.concatenate([q[2] for q in parts])
        side = rowdot(n_g[parent], directions) >= 0.0
        origins = p[parent] + n_g[parent] * np.where(side, self.eps, -self.eps)[:, None]
        weights = np.repeat(shares[:, None], 3, axis=1)
        return origins, directions, weights, parent, kind

    # -- the image -------------------------------------------------------------------------

    def _compose(self, colour, covered, depth_z, W: int, H: int, s: int):
        """Box-filter the samples (H s * W s, 3) to rgb (H, W, 3) and mask (H, W), the
        background behind uncovered samples; fog on the covered ones first."""
        scene = self.scene
        if scene.fog is not None and covered.any():
            colour[covered] = apply_fog(colour[covered], depth_z, scene.fog)
        colour[~covered] = self.background  # (in [0, 1]: the clip keeps it)
        np.clip(colour, 0.0, 1.0, out=colour)
        if s == 1:
            return colour.reshape(H, W, 3), covered.reshape(H, W).astype(np.float64)
        rgb = colour.reshape(H, s, W, s, 3).mean(axis=(1, 3))
        mask = covered.reshape(H, s, W, s).mean(axis=(1, 3))
        return np.ascontiguousarray(np.clip(rgb, 0.0, 1.0)), np.ascontiguousarray(mask)


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _interpolate(corners: np.ndarray, face: np.ndarray, w: np.ndarray) -> np.ndarray:
    """w0 c0 + w1 c1 + w2 c2 (k, 3) column-major float32: the corner values (3 corners, 3,
    m) of the faces (k,) weighted by the barycentric weights w (k, 3) float32."""
    c = np.take(corners, face, axis=2)  # (3 corners, 3, k): contiguous rows of k
    w = w.T
    out = c[0] * w[0]
    out += c[1] * w[1]
    out += c[2] * w[2]
    return out.T


def _rows(a: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """a[rows] for a (n, 3): (k, 3) column-major, the tracer's layout for per-hit arrays.
    ``np.take`` copies a source that is not contiguous along its axis, so a column-major a
    is gathered column by column and any other as rows of 3 (then turned)."""
    if a.flags.f_contiguous:
        return np.take(a.T, rows, axis=1).T
    return np.asfortranarray(np.take(a, rows, axis=0))


def _subset(hits, rows: np.ndarray):
    """The hits of rays ``rows`` (flat), as a ``Hits`` of shape (k,)."""
    return type(hits)(
        distance=hits.distance.reshape(-1)[rows],
        object=hits.object.reshape(-1)[rows],
        face=hits.face.reshape(-1)[rows],
        barycentric=_rows(hits.barycentric.reshape(-1, 3), rows),
    )


def _scatter(colour: np.ndarray, sample: np.ndarray, values: np.ndarray) -> None:
    """colour[sample] += values, samples repeated or not (a sample's rays at one depth may
    be several: its mirror and its refracted ray)."""
    n = len(colour)
    for c in range(3):
        colour[:, c] += np.bincount(sample, weights=values[:, c], minlength=n)


def _add(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[stage] = timings.get(stage, 0.0) + seconds
