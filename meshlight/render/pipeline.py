"""The render pipeline: scene -> mesh -> eye -> clip -> rasterize -> shade -> fog -> Image.

Deferred: visibility is resolved first (``rasterize``), then each visible pixel (sample) is
shaded once. Supersampling renders s x s samples per pixel (at the sample positions of
``CameraMatrices.pixel_rays``) and box-filters them down; the coverage mask is the fraction
of covered samples. Fog applies to the surface only, never to the background, at each
pixel's own distance |z_eye| (exact, even on faces clipped at the near plane).

Memory: the big per-frame arrays (the image's rgb and mask included) come from the bounded
buffer pool ``buffers.BUFFERS`` (at most 64 MB kept), so a stream of renders of one scene
reuses the same memory instead of page-faulting it in every frame; an image the caller
keeps is never touched by later renders.
"""

from __future__ import annotations

import time
from importlib import import_module

import numpy as np

from ..errors import MeshlightError
from ..mesh import Mesh
from ..scene import Scene
from .buffers import empty_buffer, iota
from .camera import CameraMatrices, transform_rows
from .fog import apply_fog
from .image import Image
from .interpolate import interpolate
from .lighting import eye_space_lights
from .raster import rasterize
from .shading import EyeMesh, shade_flat, shade_gouraud, shade_phong


def _lazy(module: str, name: str, what: str):
    try:
        return getattr(import_module(module), name)
    except (ImportError, AttributeError):
        raise MeshlightError(
            f"{what} needs {module}.{name}, which this installation does not have yet"
        ) from None


def build_mesh(scene: Scene, timings: dict[str, float] | None = None) -> tuple[Mesh, Mesh | None]:
    """(mesh, original): the sphere built or the file loaded, simplified if asked, without
    normals; original is the loaded file's mesh before simplifying (None for spheres and
    unsimplified files). Records "build" seconds in ``timings``."""
    timings = {} if timings is None else timings
    spec = scene.mesh
    if spec.path is not None:
        load_mesh = _lazy("meshlight.io", "load_mesh", "mesh.path")
        t0 = time.perf_counter()
        try:
            mesh = load_mesh(spec.path)
        except MeshlightError as e:  # say which scene key named the file
            raise MeshlightError(f"{scene.source or '<scene>'}: mesh.path: {e}") from e
    else:
        s = spec.sphere
        sphere = _lazy("meshlight.geometry.sphere", "sphere", "mesh.sphere")
        t0 = time.perf_counter()
        if s.base == "uv":
            mesh = sphere("uv", stacks=s.stacks, slices=s.slices, radius=s.radius)
        else:
            mesh = sphere(s.base, level=s.level, frequency=s.frequency, radius=s.radius)
    original = None
    if spec.simplify is not None:
        simplify = _lazy("meshlight.geometry.simplify", "simplify", "mesh.simplify")
        s = spec.simplify
        original = mesh if spec.path is not None else None
        mesh = simplify(
            mesh, faces=s.faces, ratio=s.ratio, method=s.method, preserve_border=s.preserve_border
        ).mesh
    _add(timings, "build", time.perf_counter() - t0)
    return mesh, original


def _add(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[stage] = timings.get(stage, 0.0) + seconds


def prepare_mesh(
    scene: Scene,
    timings: dict[str, float] | None = None,
    built: tuple[Mesh, Mesh | None] | None = None,
) -> Mesh:
    """The scene's mesh with normals, ready to render.

    Builds the sphere or loads ``mesh.path``, simplifies it if ``mesh.simplify`` asks,
    computes normals (``mesh.normals`` weighting, ``mesh.crease_angle`` degrees) and refines
    the silhouette for the scene's camera and image size if ``mesh.refine_silhouette`` asks.

    Refinement puts new vertices on the smooth surface the mesh stands for: the exact sphere
    for sphere scenes (simplified or not), the original file's mesh (closest point) when the
    file was simplified, else PN triangles built from the mesh's normals. Their normals are
    that surface's (exact ones on a sphere); the old vertices keep the normals computed
    before refining (so refinement does not change the shading away from the silhouette).
    The original mesh, as a surface, carries the scene's normals too. With creases
    (crease_angle < 180, per-corner normals, which refinement cannot carry) the smooth
    normals of the same weighting guide the refinement and the crease normals are computed
    on the refined mesh. Records seconds in ``timings`` (module imports excluded): "build"
    (build, simplify, refine) and "normals". built: ``build_mesh(scene)`` already done.
    """
    timings = {} if timings is None else timings
    spec = scene.mesh
    mesh, original = build_mesh(scene, timings) if built is None else built
    compute_normals = _lazy("meshlight.geometry.normals", "compute_normals", "mesh.normals")
    creased = spec.crease_angle < 180.0 and spec.normals not in ("exact", "file")
    t0 = time.perf_counter()
    smooth_angle = 180.0 if spec.refine_silhouette is not None else spec.crease_angle
    mesh = compute_normals(mesh, spec.normals, crease_angle_deg=smooth_angle)
    if spec.refine_silhouette is not None and original is not None:
        original = compute_normals(original, spec.normals, crease_angle_deg=spec.crease_angle)
    _add(timings, "normals", time.perf_counter() - t0)
    if spec.refine_silhouette is None:
        return mesh
    refine = _lazy("meshlight.geometry.silhouette", "refine_silhouette", "mesh.refine_silhouette")
    t0 = time.perf_counter()
    camera = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    mesh = refine(mesh, camera, max_error_px=spec.refine_silhouette.max_error_px, surface=original)
    _add(timings, "build", time.perf_counter() - t0)
    if creased:
        t0 = time.perf_counter()
        mesh = compute_normals(mesh, spec.normals, crease_angle_deg=spec.crease_angle)
        _add(timings, "normals", time.perf_counter() - t0)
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
    clip = transform_rows(cam.projection @ cam.view, xyz, 4)
    frags = rasterize(
        clip.T,
        mesh.faces,
        W * s,
        H * s,
        cull_backfaces=scene.render.cull_backfaces and not two_side,
    )
    t1 = time.perf_counter()

    eye = EyeMesh(mesh.vertices, mesh.faces, mesh.normals, mesh.normal_faces, cam.view)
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
        colours = apply_fog(colours, _fog_distance(frags, eye), scene.fog)
    rgb, mask = _compose(frags.pixels, colours, scene.image.background[:3], W, H, s)
    t2 = time.perf_counter()
    _add(timings, "rasterize", t1 - t0)
    _add(timings, "shade", t2 - t1)
    return Image(rgb=rgb, mask=mask, timings=timings)


def _fog_distance(frags, eye: EyeMesh) -> np.ndarray:
    """|z_eye| (P,) of the surface point at each covered pixel: the signed eye-space z is
    interpolated (perspective-correct, exact for the plane of the face) and then made
    positive. (Interpolating the vertices' |z| instead is wrong for a face with a corner
    behind the eye, clipped at the near plane: OpenGL permits that per-vertex
    approximation, and Mesa makes it, but the scene format asks for |z_eye| per pixel.)"""
    if len(frags.pixels) == 0:
        return np.zeros(0)
    return np.abs(interpolate(frags, eye.points[:, 2], eye.faces, "perspective"))


def _compose(pixels, colours, background, W: int, H: int, s: int):
    """Scatter sample colours (P, 3) at flat sample indices ``pixels`` (P,) of the
    (H s, W s) sample grid over the background and box-filter s x s samples per pixel:
    rgb (H, W, 3) float64 and mask (H, W), the covered fraction of each pixel's samples.

    Without supersampling, one gather: every pixel's row in a palette of the P colours and
    the background (row P), so rgb is written once, in order. Supersampled, the covered
    samples are summed straight into their pixels (bincount), so no full-size sample buffer
    is made. The images come from the buffer pool (``buffers.empty_buffer``)."""
    bg = np.asarray(background, dtype=np.float64)
    n = H * W
    if s == 1:
        P = len(pixels)
        row = empty_buffer(n, np.intp)  # (take converts other index types in a temporary)
        row.fill(P)
        row[pixels] = iota(P)
        palette = empty_buffer((P + 1, 3))
        for c in range(3):
            palette[:P, c] = colours[:, c]
        palette[P] = bg
        rgb = empty_buffer((n, 3))
        np.take(palette, row, axis=0, out=rgb, mode="clip")  # ("clip": rows are valid)
        mask = empty_buffer(n)
        np.not_equal(row, P, out=mask, casting="unsafe")
        return rgb.reshape(H, W, 3), mask.reshape(H, W)
    row, col = np.divmod(pixels, W * s)
    pixel = (row // s) * W + col // s
    mask = np.bincount(pixel, minlength=n) / float(s * s)
    rgb = np.empty((n, 3))
    for c in range(3):
        rgb[:, c] = np.bincount(pixel, weights=colours[:, c], minlength=n) / float(s * s)
    rgb += (1.0 - mask)[:, None] * bg
    return np.clip(rgb, 0.0, 1.0).reshape(H, W, 3), mask.reshape(H, W)
