"""The render pipeline: scene -> mesh -> eye -> clip -> rasterize -> shade -> fog -> Image.

Deferred: visibility is resolved first (``rasterize``), then each visible pixel (sample) is
shaded once. Supersampling renders s x s samples per pixel (at the sample positions of
``CameraMatrices.pixel_rays``) and box-filters them down; the coverage mask is the fraction
of covered samples. Fog applies to the surface only, never to the background.
"""

from __future__ import annotations

import time
from importlib import import_module

import numpy as np

from ..errors import MeshlightError
from ..mesh import Mesh
from ..scene import Scene
from .camera import CameraMatrices
from .fog import apply_fog
from .image import Image
from .lighting import eye_space_lights
from .raster import rasterize
from .shading import EyeMesh, eye_distance, shade_flat, shade_gouraud, shade_phong


def _lazy(module: str, name: str, what: str):
    try:
        return getattr(import_module(module), name)
    except (ImportError, AttributeError):
        raise MeshlightError(
            f"{what} needs {module}.{name}, which this installation does not have yet"
        ) from None


def _build(scene: Scene, timings: dict[str, float]) -> Mesh:
    """Build or load the mesh, and simplify it if asked; record "build" seconds."""
    spec = scene.mesh
    if spec.path is not None:
        load_mesh = _lazy("meshlight.io", "load_mesh", "mesh.path")
        t0 = time.perf_counter()
        mesh = load_mesh(spec.path)
    else:
        s = spec.sphere
        sphere = _lazy("meshlight.geometry.sphere", "sphere", "mesh.sphere")
        t0 = time.perf_counter()
        if s.base == "uv":
            mesh = sphere("uv", stacks=s.stacks, slices=s.slices, radius=s.radius)
        else:
            mesh = sphere(s.base, level=s.level, frequency=s.frequency, radius=s.radius)
    if spec.simplify is not None:
        simplify = _lazy("meshlight.geometry.simplify", "simplify", "mesh.simplify")
        s = spec.simplify
        mesh = simplify(
            mesh, faces=s.faces, ratio=s.ratio, method=s.method, preserve_border=s.preserve_border
        ).mesh
    _add(timings, "build", time.perf_counter() - t0)
    return mesh


def _add(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[stage] = timings.get(stage, 0.0) + seconds


def prepare_mesh(scene: Scene, timings: dict[str, float] | None = None) -> Mesh:
    """The scene's mesh with normals, ready to render.

    Builds the sphere or loads ``mesh.path``, simplifies it if ``mesh.simplify`` asks,
    computes normals (``mesh.normals`` weighting, ``mesh.crease_angle`` degrees) and refines
    the silhouette for the scene's camera if ``mesh.refine_silhouette`` asks. Refinement
    comes after the normals, so the old vertices keep theirs and the new ones get the
    surface's; with creases (crease_angle < 180, per-corner normals, which refinement cannot
    carry) it comes first and the normals are computed on the refined mesh. Records seconds
    in ``timings`` (module imports excluded): "build" (build, simplify, refine), "normals".
    """
    timings = {} if timings is None else timings
    spec = scene.mesh
    mesh = _build(scene, timings)
    compute_normals = _lazy("meshlight.geometry.normals", "compute_normals", "mesh.normals")
    refine_first = spec.refine_silhouette is not None and spec.crease_angle < 180.0
    if refine_first:
        mesh = _refine(scene, mesh, timings)
    t0 = time.perf_counter()
    mesh = compute_normals(mesh, spec.normals, crease_angle_deg=spec.crease_angle)
    _add(timings, "normals", time.perf_counter() - t0)
    if spec.refine_silhouette is not None and not refine_first:
        mesh = _refine(scene, mesh, timings)
    return mesh


def _refine(scene: Scene, mesh: Mesh, timings: dict[str, float]) -> Mesh:
    refine = _lazy("meshlight.geometry.silhouette", "refine_silhouette", "mesh.refine_silhouette")
    t0 = time.perf_counter()
    camera = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    mesh = refine(mesh, camera, max_error_px=scene.mesh.refine_silhouette.max_error_px)
    _add(timings, "build", time.perf_counter() - t0)
    return mesh


def _check_mesh(mesh: Mesh) -> None:
    if mesh.normals is None:
        raise MeshlightError(
            f"{mesh.name}: the mesh has no normals; compute them first (prepare_mesh does)"
        )
    for what, a in (("vertex positions", mesh.vertices), ("normals", mesh.normals)):
        if not np.isfinite(a).all():
            raise MeshlightError(f"{mesh.name}: {what} contain NaN or infinite values")


def render(
    scene: Scene, mesh: Mesh | None = None, timings: dict[str, float] | None = None
) -> Image:
    """Render ``scene`` to an ``Image``.

    mesh: a prepared mesh (with normals) to render instead of ``prepare_mesh(scene)``.
    timings: a dict to record seconds per stage in (also returned as ``Image.timings``):
    "build", "normals" (when the mesh is prepared here), "rasterize" (transform, clipping,
    culling, rasterization) and "shade" (lighting, fog, filtering).
    """
    timings = {} if timings is None else timings
    if mesh is None:
        mesh = prepare_mesh(scene, timings)
    _check_mesh(mesh)
    s = scene.image.samples
    W, H = scene.image.width, scene.image.height
    two_side = scene.light_model.two_side

    t0 = time.perf_counter()
    cam = CameraMatrices.from_camera(scene.camera, W * s, H * s)
    xyz = mesh.vertices.T  # (3, n) rows, strided: cheaper than copying them
    clip = _transform(cam.projection @ cam.view, xyz, 4)
    frags = rasterize(
        clip.T,
        mesh.faces,
        W * s,
        H * s,
        cull_backfaces=scene.render.cull_backfaces and not two_side,
    )
    t1 = time.perf_counter()

    points = np.ascontiguousarray(_transform(cam.view, xyz, 3).T)
    normals = np.ascontiguousarray(_transform(cam.view, mesh.normals.T, 3, rotate_only=True).T)
    eye = EyeMesh(points, mesh.faces, normals, mesh.normal_faces)
    lights = eye_space_lights(scene.lights, cam.view)
    args = (frags, eye, lights, scene.material, scene.light_model, scene.render.reflection)
    shading = scene.render.shading
    if shading == "flat":
        colours = shade_flat(*args)
    elif shading == "gouraud":
        colours = shade_gouraud(*args, scene.render.interpolation)
    else:
        colours = shade_phong(*args, scene.render.interpolation)
    if scene.fog is not None:
        colours = apply_fog(colours, eye_distance(frags, eye), scene.fog)
    rgb, mask = _compose(frags.pixels, colours, scene.image.background[:3], W, H, s)
    t2 = time.perf_counter()
    _add(timings, "rasterize", t1 - t0)
    _add(timings, "shade", t2 - t1)
    return Image(rgb=rgb, mask=mask, timings=timings)


def _transform(m: np.ndarray, xyz: np.ndarray, rows: int, rotate_only: bool = False):
    """The first ``rows`` rows of m (4, 4) applied to points given as rows xyz (3, n):
    (rows, n). rotate_only: directions (the upper 3 x 3 only). Written out per row rather
    than as a matrix product, so it never waits on BLAS threads (which stall badly when the
    machine is busy)."""
    out = np.empty((rows, xyz.shape[1]))
    for i in range(rows):
        o = out[i]
        np.multiply(xyz[0], m[i, 0], out=o)
        o += m[i, 1] * xyz[1]
        o += m[i, 2] * xyz[2]
        if not rotate_only:
            o += m[i, 3]
    return out


def _compose(pixels, colours, background, W: int, H: int, s: int):
    """Scatter sample colours over the background and box-filter s x s samples per pixel."""
    bg = np.asarray(background, dtype=np.float64)
    if s == 1:
        rgb = np.empty((H * W, 3))
        rgb[:] = bg
        rgb[pixels] = colours
        mask = np.zeros(H * W)
        mask[pixels] = 1.0
        return rgb.reshape(H, W, 3), mask.reshape(H, W)
    n = H * s * W * s
    samples = np.empty((n, 3), dtype=np.float32)  # float32 halves the big buffer
    samples[:] = bg
    samples[pixels] = colours
    cover = np.zeros(n, dtype=np.float32)
    cover[pixels] = 1.0
    rgb = samples.reshape(H, s, W, s, 3).mean(axis=(1, 3), dtype=np.float64)
    mask = cover.reshape(H, s, W, s).mean(axis=(1, 3), dtype=np.float64)
    return np.clip(rgb, 0.0, 1.0), mask
