"""The exact reference image of a scene's smooth surface (design/metrics.md, "The exact
reference").

One ray per pixel sample through the same camera as the rasterizer (``CameraMatrices.
pixel_rays``: pixel centres, or an s x s grid per pixel with ``image.samples = s``), the
exact intersection with the surface, the exact position and normal there, and the same
lighting kernel (``lighting.light``) and fog (``fog.apply_fog``, distance |z_eye| of the hit)
as the rasterizer; samples are box filtered to pixels exactly as the rasterizer supersamples.

The surface is a record of :mod:`meshlight.shapes` (a ``Sphere``, ``Ellipsoid`` or
``Torus``): it supplies the ray intersections (``ray_roots``: every root of the line, sorted,
root j entering the solid for even j), the exact normals at the hits (``hit_normals``) and
its contour generator for the outline (``contour``). Tracing happens in eye space (the
record moved there by ``in_frame``), so a sphere's image is computed exactly as before the
other surfaces existed.

Semantics shared with the rasterizer: a surface point is visible when it lies between the
near and far planes (the rasterizer clips there); the nearest visible point wins (GL_LESS).
The outside of the surface is front facing; its inside (seen from an eye inside the solid,
or through a near-plane cut) is back facing and is dropped with ``render.cull_backfaces``
unless ``light_model.two_side`` (the rasterizer's rule; the ray then goes on to the next
front face, as the rasterizer's culled triangles let it), else lit with the negated normal
when ``light_model.two_side`` and with +n when not (as OpenGL does). Samples that hit
nothing get ``image.background`` (not fogged, as glClear).
A torus hides parts of itself: the nearest visible root is the one seen (self-occlusion),
and its outline (:class:`SurfaceOutline`) has the inner silhouette of the hole and the
contours where the tube passes in front of itself.

The surface is the one the scene's mesh approximates: ``mesh.sphere`` (centre at the
origin, ``radius``) or ``mesh.surface`` (an ellipsoid or torus centred at the origin),
unless ``render_reference(scene, surface=...)`` is given one; the tessellation settings do
not matter here.

A scene of several objects (``[[objects]]``): every object is traced, each pixel seeing the
nearest visible hit of all, lit with that object's front or back material
(``world_surfaces``). A sphere or surface placed by a similarity (rotation, uniform positive
scale, translation) is its record moved and scaled; placed by any other affine model (a
non-uniform scale, a mirror) it is traced in object space (``Placed``: the ray mapped by the
inverse model, solved there, the normal mapped back by the inverse transpose), exact as
well; a mirror's outside faces away (its winding turns, as in OpenGL). Planes and boxes are
their own exact surface (flat faces, their flat normals), traced with Embree
(``raycast.RayScene``). Objects with no exact surface (mesh files) are traced as the mesh
the caller gives (``meshes``: a study gives its finest tessellation), shaded with its
interpolated normals, and named in ``ReferenceImage.inexact``. Back faces are dropped as
the rasterizer drops them (``render.cull_backfaces`` and not ``light_model.two_side``). The
outline is then None (each object's silhouette is only partly seen).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..camera import CameraMatrices
from ..errors import MeshlightError
from ..mesh import Mesh
from ..shapes import SURFACE_TYPES, Sphere
from .fog import apply_fog
from .lighting import light
from .lights import eye_space_lights
from .outline import SphereOutline, SurfaceOutline
from .raycast import Hits, RayScene
from .world import WorldObject, material_palettes

__all__ = [
    "ReferenceImage",
    "SphereOutline",
    "SurfaceOutline",
    "outline_of",
    "reference_surface",
    "render_limit_reference",
    "render_reference",
]

_CHUNK_RAYS = 1 << 19  # rays traced per batch (bounds the temporaries to ~100 MB)


@dataclass(frozen=True, eq=False)
class ReferenceImage:
    """The exact image of a scene's surface.

    rgb (H, W, 3) float64 in [0, 1] (background where nothing is hit); mask (H, W) float64
    coverage fraction (box filter of the samples, as the rasterizer); n_dot_v (H, W)
    float64: n . v at the point the pixel centre's ray sees, n the outward unit normal and
    v the unit vector to the eye (negative on back faces), 0 where the ray hits nothing;
    depth (H, W) float64 |z_eye| of that point (0 where nothing); outline: the exact
    silhouette (None when the eye is inside the solid, and for a Loop limit reference);
    timings: seconds per stage ("trace", "shade"; "build", "rasterize" for a Loop limit
    reference); accuracy: for a Loop limit reference, how far it is from exact
    (``loop_limit.limit_accuracy``), None for the exact ray casts; objects: the names of the
    objects a scene of ``[[objects]]`` traced (empty for one surface); inexact: those of
    them with no exact reference, drawn as their mesh ("objects 2 (teapot)"); background (3,) the
    scene's background colour, which rgb shows where nothing is hit.
    """

    rgb: np.ndarray
    mask: np.ndarray
    n_dot_v: np.ndarray
    depth: np.ndarray
    outline: SphereOutline | SurfaceOutline | None
    timings: dict[str, float] = field(default_factory=dict)
    accuracy: dict[str, float] | None = None
    objects: tuple[str, ...] = ()
    inexact: tuple[str, ...] = ()
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape

    def to_image(self):
        """An ``Image`` of rgb and mask, with n_dot_v and depth in its ``extras``."""
        from .image import Image

        return Image(
            rgb=self.rgb,
            mask=self.mask,
            timings=dict(self.timings),
            extras={"n_dot_v": self.n_dot_v, "depth": self.depth},
            background=self.background,
        )

    def save(self, path, alpha: bool = False, bits: int = 8):
        """Save like ``Image.save`` (PNG 8 or 16 bits, with alpha or not, or the .npy float
        stack, atomically); the path."""
        return self.to_image().save(path, alpha=alpha, bits=bits)


def reference_surface(scene):
    """The exact surface behind a scene's mesh (a ``meshlight.shapes`` record):
    ``mesh.sphere`` -> ``Sphere(radius)``, ``mesh.surface`` -> its ``Ellipsoid`` or ``Torus``;
    MeshlightError for a mesh file (``mesh.path``)."""
    spec = scene.mesh
    if spec.surface is not None:
        return spec.surface.record()
    if spec.sphere is None:
        source = next((k for k in type(spec).SOURCES if getattr(spec, k) is not None), "path")
        if source != "path":  # a plane or box: exact as a mesh, traced by the world reference
            raise MeshlightError(
                f"the exact reference of a scene's lone [mesh] needs mesh.sphere or "
                f"mesh.surface, not mesh.{source}; put the {source} in an [[objects]] entry, "
                "where the world reference traces planes and boxes exactly (their faces are "
                "the surface)"
            )
        raise MeshlightError(
            f"the exact reference needs a sphere or surface scene (mesh.sphere, "
            f"mesh.surface); this scene has mesh.path = {str(spec.path)!r}. Only analytic "
            "surfaces have an exact reference (render_reference(scene, surface=...) takes a "
            "Sphere, Ellipsoid or Torus): compare other meshes with the same mesh rendered "
            "from its finest version"
        )
    return Sphere(radius=float(spec.sphere.radius))


def world_surfaces(scene) -> tuple[list[tuple], list[tuple]]:
    """The objects of a scene's ``[[objects]]`` as the world reference traces them:
    (traced, meshed). traced: (name, record, front material, back material) for the spheres
    and surfaces, their records in world coordinates (moved and scaled for a similarity,
    else a ``Placed`` record); meshed: (index, name, exact, front material, back material)
    for the others, exact True for planes and boxes (flat faces: their mesh is the surface),
    False for mesh files (no exact reference)."""
    own = [(o.material, o.back_material) for o in scene.objects]
    front, back = material_palettes(own, scene.material, scene.back_material)
    traced, meshed = [], []
    for i, o in enumerate(scene.objects):
        name = o.name or f"objects[{i}]"
        spec = o.mesh
        if spec.sphere is None and spec.surface is None:
            meshed.append((i, name, spec.flat_source is not None, front[i], back[i]))
            continue
        m = o.model
        a, t = m[:3, :3], m[:3, 3]
        scale = float(np.linalg.norm(a, axis=0).mean())  # every column's length, if similar
        rotation = a / scale
        proper = np.linalg.det(a) > 0  # not a mirror: the outside stays the front
        if not (proper and np.allclose(rotation.T @ rotation, np.eye(3), rtol=0, atol=1e-12)):
            local = Sphere(radius=float(spec.sphere.radius)) if spec.sphere else None
            record = Placed(local or spec.surface.record(), a, t)
            traced.append((name, record, front[i], back[i]))
            continue
        if spec.sphere is not None:
            record = Sphere(radius=float(spec.sphere.radius) * scale)
        elif spec.surface.kind == "ellipsoid":
            record = type(spec.surface.record())(axes=tuple(scale * x for x in spec.surface.axes))
        else:
            torus = spec.surface
            record = type(torus.record())(
                major=torus.major * scale,
                minor=torus.minor * scale,
                allow_self_intersection=torus.allow_self_intersection,
            )
        traced.append((name, record.in_frame(rotation, t), front[i], back[i]))
    return traced, meshed


def inexact_objects(scene) -> list[tuple[int, str]]:
    """(index, name) of the objects of a scene's ``[[objects]]`` that have no exact
    reference (mesh files: the reference draws them as the mesh it is given)."""
    return [(i, name) for i, name, exact, *_ in world_surfaces(scene)[1] if not exact]


@dataclass(frozen=True, eq=False)
class Placed:
    """A record of :mod:`meshlight.shapes` (object coordinates) placed by any affine model
    x = a @ x_obj + t (a (3, 3) non-singular, t (3,)): the exact surface of the object, with
    the records' ray interface (``ray_roots``, ``hit_normals``, ``in_frame``). ``mirror``:
    det a < 0 (the outside then faces away, as the model turns the faces' winding)."""

    record: object
    a: np.ndarray
    t: np.ndarray

    @cached_property
    def _inverse(self) -> np.ndarray:
        return np.linalg.inv(self.a)

    @property
    def mirror(self) -> bool:
        return bool(np.linalg.det(self.a) < 0)

    def ray_roots(self, origin, directions: np.ndarray) -> np.ndarray:
        """(k, m): the record's roots of the ray in object space, o' = a^-1 (o - t) and
        d' = a^-1 d of length L (unit d'/L there), divided by L (the same points)."""
        inv = self._inverse
        o = inv @ (np.asarray(origin, dtype=np.float64) - self.t)
        d = directions @ inv.T
        length = np.linalg.norm(d, axis=1)
        return self.record.ray_roots(o, d / length[:, None]) / length[:, None]

    def hit_normals(self, points: np.ndarray) -> np.ndarray:
        """The record's normals at the points in object space, by the inverse transpose."""
        n = self.record.hit_normals((points - self.t) @ self._inverse.T) @ self._inverse
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def in_frame(self, rotation, translation) -> Placed:
        """The same surface in the coordinates x' = rotation @ x + translation."""
        r = np.asarray(rotation, dtype=np.float64)
        return Placed(self.record, r @ self.a, r @ self.t + np.asarray(translation))


def outline_of(surface, camera: CameraMatrices):
    """The exact outline of ``surface`` seen through ``camera``: a ``SphereOutline`` for a
    sphere, a ``SurfaceOutline`` otherwise; None when the eye is inside the solid."""
    eye = camera.eye_position
    if isinstance(surface, Sphere):
        centre = np.asarray(surface.center, dtype=np.float64)
        if np.linalg.norm(eye - centre) <= surface.radius:
            return None
        return SphereOutline(camera, centre, surface.radius)
    if surface.inside(eye[None, :])[0] or surface.distance(eye[None, :])[0] == 0.0:
        return None
    return SurfaceOutline(camera, surface)


def first_visible(
    roots: np.ndarray, d_eye: np.ndarray, near: float, far: float, cull: bool, mirror=False
):
    """The hit each eye-space ray sees among its surface's roots.

    roots (k, m) sorted ray parameters (NaN-padded, root j entering the solid for even j),
    d_eye (k, 3) unit directions from the eye: the first root with t > 0 whose depth -t d_z
    lies in [near, far], skipping back faces (odd j; even j for a ``mirror``, whose
    outside faces away) when ``cull``. Returns (t (k,), hit (k,)
    bool, front (k,) bool); t is NaN where nothing is hit.
    """
    depth = -roots * d_eye[:, 2:3]
    with np.errstate(invalid="ignore"):
        visible = (roots > 0.0) & (depth >= near) & (depth <= far)
    front_root = np.arange(roots.shape[1]) % 2 == (1 if mirror else 0)
    if cull:
        visible &= front_root
    first = np.argmax(visible, axis=1)
    hit = visible[np.arange(len(roots)), first]
    t = np.where(hit, roots[np.arange(len(roots)), first], np.nan)
    return t, hit, hit & front_root[first]


def _image_buffers(width: int, height: int, s: int):
    """(rgb (H, W, 3), mask (H, W), n_dot_v (H W,), depth (H W,), rows): the reference's
    outputs to fill and how many image rows of s x s samples one chunk of rays traces."""
    rgb = np.empty((height, width, 3))
    mask = np.empty((height, width))
    n_dot_v = np.zeros(height * width)
    depth = np.zeros(height * width)
    return rgb, mask, n_dot_v, depth, max(1, _CHUNK_RAYS // (width * s * s))


def render_reference(scene, surface=None, meshes=None) -> ReferenceImage:
    """The exact image of ``scene``'s surface: see the module docstring.

    surface: a ``Sphere``, ``Ellipsoid`` or ``Torus`` (world coordinates) to cast instead of
    the scene's own (``reference_surface``: its ``mesh.sphere`` or ``mesh.surface``).
    Raises MeshlightError for mesh scenes (``mesh.path``) without a surface: they have no
    exact reference. meshes: for a scene of ``[[objects]]``, {object index: Mesh (object
    coordinates)} for its mesh-file objects, drawn as these meshes (``ReferenceImage.
    inexact`` names them); MeshlightError naming one that is not given.
    """
    if surface is None and scene.objects:
        return _render_world_reference(scene, meshes)
    if surface is None:
        surface = reference_surface(scene)
    elif not isinstance(surface, SURFACE_TYPES):
        raise MeshlightError(
            "render_reference: surface must be a Sphere, Ellipsoid or Torus "
            f"(meshlight.shapes), got {type(surface).__name__}"
        )
    width, height, s = scene.image.width, scene.image.height, scene.image.samples
    cam = CameraMatrices.from_camera(scene.camera, width, height)
    outline = outline_of(surface, cam)
    lights = eye_space_lights(scene.lights, cam.view)
    rot = cam.view[:3, :3]
    eye_surface = surface.in_frame(rot, cam.view[:3, 3])  # traced from the origin, in eye space
    origin = np.zeros(3)
    near, far = scene.camera.near, scene.camera.far
    two_side = scene.light_model.two_side
    cull = scene.culls_back_faces
    background = np.asarray(scene.image.background[:3], dtype=np.float64)
    timings = {"trace": 0.0, "shade": 0.0}

    _, dirs = cam.pixel_rays(s)  # (H s, W s, 3) world
    rgb, mask, n_dot_v, depth, rows = _image_buffers(width, height, s)
    for r0 in range(0, height, rows):
        r1 = min(height, r0 + rows)
        t0 = time.perf_counter()
        d = dirs[r0 * s : r1 * s].reshape(-1, 3) @ rot.T
        t, hit, front = first_visible(eye_surface.ray_roots(origin, d), d, near, far, cull)
        p = t[hit, None] * d[hit]
        n = eye_surface.hit_normals(p)
        if s == 1:  # the samples are the pixel centres: n . v and depth from these hits
            at = r0 * width + np.flatnonzero(hit)
            n_dot_v[at] = -np.einsum("ij,ij->i", n, d[hit])
            depth[at] = np.abs(p[:, 2])
        if two_side:
            n[~front[hit]] *= -1.0
        t1 = time.perf_counter()
        color = np.empty((len(d), 3))
        color[:] = background
        color[hit] = apply_fog(
            light(p, n, lights, scene.material, scene.light_model, scene.render.reflection),
            np.abs(p[:, 2]),
            scene.fog,
        )
        rgb[r0:r1] = color.reshape(r1 - r0, s, width, s, 3).mean(axis=(1, 3))
        mask[r0:r1] = hit.reshape(r1 - r0, s, width, s).mean(axis=(1, 3))
        timings["trace"] += t1 - t0
        timings["shade"] += time.perf_counter() - t1

    if s > 1:  # the pixel centres' rays, for n . v and depth
        t0 = time.perf_counter()
        d = cam.pixel_rays(1)[1].reshape(-1, 3) @ rot.T
        t, hit, _ = first_visible(eye_surface.ray_roots(origin, d), d, near, far, cull)
        p = t[hit, None] * d[hit]
        n_dot_v[hit] = -np.einsum("ij,ij->i", eye_surface.hit_normals(p), d[hit])
        depth[hit] = np.abs(p[:, 2])
        timings["trace"] += time.perf_counter() - t0
    return ReferenceImage(
        rgb=rgb,
        mask=mask,
        n_dot_v=n_dot_v.reshape(height, width),
        depth=depth.reshape(height, width),
        outline=outline,
        timings=timings,
        background=tuple(scene.image.background[:3]),
    )


def _nearest(surfaces, d: np.ndarray, near: float, far: float, cull: bool):
    """For eye-space rays d (k, 3) from the eye: (t (k,) the nearest visible hit of any of
    ``surfaces`` (eye-space records), which (k,) its surface's index or -1, front (k,))."""
    best_t = np.full(len(d), np.inf)
    which = np.full(len(d), -1, dtype=np.int64)
    front = np.zeros(len(d), dtype=bool)
    for j, surface in enumerate(surfaces):
        roots = surface.ray_roots(np.zeros(3), d)
        mirror = getattr(surface, "mirror", False)
        t, hit, f = first_visible(roots, d, near, far, cull, mirror)
        closer = hit & (t < best_t)  # GL_LESS: the first of equal depths stays
        best_t[closer], which[closer], front[closer] = t[closer], j, f[closer]
    return best_t, which, front


class _MeshedParts:
    """The objects a world reference traces as meshes, in eye space in one Embree BVH:
    ``meshes`` (index -> object-space Mesh) gives the non-exact ones, planes and boxes are
    built here. ``trace(d)`` -> (t, part, front, normals) per ray."""

    _ROUNDS = 16  # culled back faces passed through per ray, at most

    def __init__(self, scene, meshed, meshes, view: np.ndarray) -> None:
        from ..geometry.primitives import box, plane

        eye_meshes, self.flat, self.sign = [], [], []
        for i, name, exact, *_ in meshed:
            o = scene.objects[i]
            spec = o.mesh
            if spec.plane is not None:
                mesh = plane(spec.plane.size, spec.plane.subdivisions)
            elif spec.box is not None:
                mesh = box(spec.box.size, spec.box.subdivisions)
            elif meshes is not None and i in meshes:
                mesh = meshes[i]
            else:
                raise MeshlightError(
                    f"objects[{i}] ({name}): a mesh file has no exact reference; pass the mesh "
                    f"to draw it as (render_reference(scene, meshes={{{i}: mesh}}))"
                )
            w = WorldObject(mesh, o.model).world_mesh
            r, t = view[:3, :3], view[:3, 3]
            normals = None if w.normals is None else w.normals @ r.T
            eye_meshes.append(Mesh(w.vertices @ r.T + t, w.faces, normals, w.normal_faces))
            self.flat.append(exact)
            self.sign.append(1.0 if np.linalg.det(o.model[:3, :3]) > 0 else -1.0)
        self.rays = RayScene(eye_meshes)
        self.flat, self.sign = np.array(self.flat), np.array(self.sign)

    def trace(self, d: np.ndarray, near: float, far: float, cull: bool):
        """For eye-space unit rays d (k, 3) from the eye: t (k,) the nearest visible hit (inf
        where none), part (k,) the meshed object's position in ``meshed`` or -1, front (k,)
        (counter-clockwise on screen), normals (k, 3) there: a flat object's face normal
        (outward), another's interpolated normals."""
        ahead = d[:, 2] < 0.0
        lo = np.where(ahead, near / np.where(ahead, -d[:, 2], 1.0), 0.0)
        hi = np.where(ahead, far / np.where(ahead, -d[:, 2], 1.0), 0.0)
        hits = self.rays.intersect(np.zeros(3), d, lo, hi, precise=True)
        t, part, face = hits.distance.copy(), hits.object.copy(), hits.face.copy()
        bary = hits.barycentric.copy()
        part[~ahead], t[~ahead] = -1, np.inf
        for _ in range(self._ROUNDS if cull else 0):  # go on through culled back faces
            got = Hits(t, part, np.where(part >= 0, face, -1), bary)
            back = np.flatnonzero(
                (part >= 0) & (np.einsum("ij,ij->i", self.rays.face_normals(got), d) > 0)
            )
            if not len(back):
                break
            again = self.rays.intersect(
                np.zeros(3), d[back], np.minimum(t[back] * (1 + 1e-7), hi[back]), hi[back], True
            )
            t[back], part[back], face[back] = again.distance, again.object, again.face
            bary[back] = again.barycentric
        got = Hits(t, part, np.where(part >= 0, face, -1), bary)
        geometric = self.rays.face_normals(got)
        front = np.einsum("ij,ij->i", geometric, d) < 0
        if cull:
            part[~front], t[~front] = -1, np.inf
        normals = self.rays.shading_normals(got)
        hit = part >= 0
        flat = hit & self.flat[np.maximum(part, 0)]
        normals[flat] = geometric[flat] * self.sign[part[flat], None]
        return t, part, front & hit, normals


def _render_world_reference(scene, meshes=None) -> ReferenceImage:
    """``render_reference`` of a scene of ``[[objects]]`` (module docstring)."""
    traced, meshed = world_surfaces(scene)
    width, height, s = scene.image.width, scene.image.height, scene.image.samples
    cam = CameraMatrices.from_camera(scene.camera, width, height)
    lights = eye_space_lights(scene.lights, cam.view)
    rot = cam.view[:3, :3]
    surfaces = [record.in_frame(rot, cam.view[:3, 3]) for _, record, _, _ in traced]
    mesh_parts = _MeshedParts(scene, meshed, meshes, cam.view) if meshed else None
    materials = [(f, b) for *_, f, b in traced] + [(f, b) for *_, f, b in meshed]
    near, far = scene.camera.near, scene.camera.far
    two_side = scene.light_model.two_side
    cull = scene.culls_back_faces
    background = np.asarray(scene.image.background[:3], dtype=np.float64)
    timings = {"trace": 0.0, "shade": 0.0}

    def trace(d):
        """(t, part, front, mesh normals or None): parts are traced, then meshed."""
        t, which, front = _nearest(surfaces, d, near, far, cull)
        if mesh_parts is None:
            return t, which, front, None
        tm, part, front_m, normals = mesh_parts.trace(d, near, far, cull)
        closer = (part >= 0) & (tm < t)
        t[closer], which[closer] = tm[closer], len(surfaces) + part[closer]
        front[closer] = front_m[closer]
        return t, which, front, normals

    def normals_of(j, at, p, mesh_normals):
        return surfaces[j].hit_normals(p) if j < len(surfaces) else mesh_normals[at]

    _, dirs = cam.pixel_rays(s)
    rgb, mask, n_dot_v, depth, rows = _image_buffers(width, height, s)
    for r0 in range(0, height, rows):
        r1 = min(height, r0 + rows)
        t0 = time.perf_counter()
        d = dirs[r0 * s : r1 * s].reshape(-1, 3) @ rot.T
        t, which, front, mesh_normals = trace(d)
        color = np.empty((len(d), 3))
        color[:] = background
        shade = 0.0
        for j, (front_material, back_material) in enumerate(materials):
            at = np.flatnonzero(which == j)
            p = t[at, None] * d[at]
            n = normals_of(j, at, p, mesh_normals)
            if s == 1:
                n_dot_v[r0 * width + at] = -np.einsum("ij,ij->i", n, d[at])
                depth[r0 * width + at] = np.abs(p[:, 2])
            t1 = time.perf_counter()
            back = ~front[at] if two_side else np.zeros(len(at), dtype=bool)
            n[back] *= -1.0
            for side, material in ((~back, front_material), (back, back_material)):
                if side.any():
                    lit = light(
                        p[side], n[side], lights, material, scene.light_model,
                        scene.render.reflection,
                    )  # fmt: skip
                    color[at[side]] = apply_fog(lit, np.abs(p[side, 2]), scene.fog)
            shade += time.perf_counter() - t1
        hit = which >= 0
        rgb[r0:r1] = color.reshape(r1 - r0, s, width, s, 3).mean(axis=(1, 3))
        mask[r0:r1] = hit.reshape(r1 - r0, s, width, s).mean(axis=(1, 3))
        timings["trace"] += time.perf_counter() - t0 - shade
        timings["shade"] += shade
    if s > 1:  # the pixel centres' rays, for n . v and depth
        d = cam.pixel_rays(1)[1].reshape(-1, 3) @ rot.T
        t, which, _, mesh_normals = trace(d)
        for j in range(len(materials)):
            at = np.flatnonzero(which == j)
            p = t[at, None] * d[at]
            n_dot_v[at] = -np.einsum("ij,ij->i", normals_of(j, at, p, mesh_normals), d[at])
            depth[at] = np.abs(p[:, 2])
    return ReferenceImage(
        rgb=rgb,
        mask=mask,
        n_dot_v=n_dot_v.reshape(height, width),
        depth=depth.reshape(height, width),
        outline=None,
        timings=timings,
        objects=tuple(name for name, *_ in traced) + tuple(m[1] for m in meshed),
        inexact=tuple(f"objects {i} ({name})" for i, name, exact, *_ in meshed if not exact),
        background=tuple(scene.image.background[:3]),
    )


def render_limit_reference(
    scene,
    control,
    levels: int | None = None,
    max_error_px: float = 0.05,
    max_faces: int = 1 << 22,
) -> ReferenceImage:
    """The reference image of the Loop limit surface of a closed manifold ``control`` Mesh.

    The control mesh is subdivided ``levels`` times by Loop's scheme and every vertex pushed
    to its limit point with its exact limit normal (``loop_limit.limit_mesh``); that mesh is
    rendered with Phong shading (the exact normals interpolated per sample) at the scene's
    supersampling and lighting. Without ``levels`` the fewest levels (from 1) are taken whose
    flat triangles stand off the limit surface by at most ``max_error_px`` in the image
    (``limit_accuracy``: midpoint of every edge against the limit point the next level puts
    there), stopping before the mesh would exceed ``max_faces``. ``accuracy`` reports the
    levels, faces, that sagitta (scene units, relative, px) and the largest angle between
    the Phong-interpolated and the exact limit normal at the edge midpoints.

    n_dot_v is the interpolated normal's n . v at the pixel centre, clamped at 0 on back
    faces (a second Phong pass lit by a unit point light at the eye); depth is |z_eye| (a
    third pass whose linear fog is the depth); the outline is None: measure this
    reference's silhouettes with ``metrics.coverage_difference`` against its ``mask``.
    """
    from ..geometry.loop_limit import limit_accuracy, limit_meshes
    from .pipeline import render_mesh

    width, height = scene.image.width, scene.image.height
    cam = CameraMatrices.from_camera(scene.camera, width, height)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if levels is None:  # the first level within max_error_px, else the finest affordable
        for candidate in limit_meshes(control, cam, max_faces):
            mesh, accuracy = candidate
            if accuracy["sagitta_max_px"] <= max_error_px:
                break
    else:
        mesh, accuracy = limit_accuracy(control, levels, cam, max_faces)
    timings["build"] = time.perf_counter() - t0
    phong = scene.with_overrides({"render.shading": "phong"}, origin="render_limit_reference")
    image = render_mesh(phong, mesh, timings)
    probe = {
        "image.samples": 1,
        "image.background": [0.0, 0.0, 0.0],
        "material.ambient": [0.0, 0.0, 0.0],
        "material.specular": [0.0, 0.0, 0.0],
        "material.emission": [0.0, 0.0, 0.0],
        "light_model.ambient": [0.0, 0.0, 0.0],
        "light_model.two_side": False,
        "fog": None,
    }
    eye_light = {"space": "eye", "position": [0.0, 0.0, 0.0, 1.0], "ambient": [0.0] * 3,
                 "diffuse": [1.0] * 3, "specular": [0.0] * 3}  # fmt: skip
    lit = phong.with_overrides(
        {**probe, "material.diffuse": [1.0, 1.0, 1.0], "lights": [eye_light]},
        origin="render_limit_reference",
    )
    far = float(scene.camera.far)
    fogged = phong.with_overrides(
        {**probe, "material.diffuse": [0.0] * 3, "lights": [],
         "fog": {"mode": "linear", "start": 0.0, "end": far, "color": [1.0, 1.0, 1.0]}},
        origin="render_limit_reference",
    )  # fmt: skip
    n_dot_v = render_mesh(lit, mesh).rgb[..., 0].copy()
    depth = render_mesh(fogged, mesh).rgb[..., 0] * far
    return ReferenceImage(
        rgb=np.array(image.rgb),
        mask=np.array(image.mask),
        n_dot_v=n_dot_v,
        depth=depth,
        outline=None,
        timings=timings,
        accuracy=accuracy,
        background=tuple(scene.image.background[:3]),
    )
