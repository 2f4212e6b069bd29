"""The render pipeline: prepared mesh -> eye -> clip -> rasterize -> shade -> fog -> Image.

Deferred: visibility is resolved first (``raster.rasterize`` -> ``Fragments``), then each
visible pixel (sample) is shaded once, by the shader of the scene's ``render.shading``
(``shaders.SHADERS``, all given one ``ShadingInputs`` record). Supersampling renders s x s
samples per pixel (at the sample positions of ``CameraMatrices.pixel_rays``) and
box-filters them down; the coverage mask is the fraction of covered samples. Fog applies
to the surface only, never to the background, at each pixel's own distance |z_eye| (exact,
even on faces clipped at the near plane).

Memory and tuning: a ``Renderer`` (``context.py``; by default ``default_renderer()``)
gives the big per-frame arrays (the image's rgb and mask included) from its bounded buffer
pool, so a stream of renders of one scene reuses the same memory instead of page-faulting
it in every frame; an image the caller keeps is never touched by later renders. A big
frame gives the heap's freed memory back to the OS after rasterizing and before composing
(``Renderer.trim``): else the holes of one stage stay resident beside the next one's arrays.
"""

from __future__ import annotations

import time

import numpy as np

from ..camera import CameraMatrices, transform_rows
from ..errors import MeshlightError
from ..mesh import Mesh
from ..scene import Material, Scene
from .aovs import check_aovs, render_aovs
from .clusters import cluster_frame
from .context import Renderer, default_renderer
from .fog import apply_fog
from .image import Image
from .interpolate import interpolate
from .lights import eye_space_lights
from .raster import rasterize
from .shaders import SHADERS
from .shaders.inputs import EyeMesh, ShadingInputs
from .shadows import scene_visibility
from .world import World


def _add(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[stage] = timings.get(stage, 0.0) + seconds


def _check_mesh(mesh: Mesh) -> None:
    if mesh.normals is None:
        raise MeshlightError(
            f"{mesh.name}: the mesh has no normals; compute them first (prepare_mesh does)"
        )
    mesh.check()  # (free for a prepared mesh's frozen arrays, once checked)


def render_mesh(
    scene: Scene,
    mesh: Mesh,
    timings: dict[str, float] | None = None,
    renderer: Renderer | None = None,
    *,
    materials: tuple[Material, ...] = (),
    back_materials: tuple[Material, ...] = (),
    face_material: np.ndarray | None = None,
    vertex_material: np.ndarray | None = None,
    aovs: tuple[str, ...] = (),
) -> Image:
    """Render a prepared ``mesh`` (with normals) as ``scene`` describes it, to an ``Image``:
    one object placed as it is (``render_world`` renders several through this).

    (``meshlight.render`` builds the scene's own objects first: ``meshlight.assembly``.)
    timings: a dict to record seconds per stage in (also returned as ``Image.timings``):
    "rasterize" (transform, clipping, culling, rasterization), "shadow" (with
    ``render.shadows``: the shadow maps or the ray scene, ``shadows.scene_visibility``; the
    per-pixel tests count as shading; the mesh is its own occluder) and "shade" (lighting,
    fog, filtering). renderer: whose memory and tuning to use (None: ``default_renderer()``).
    materials, back_materials, face_material: a palette of front and back materials and
    each face's row of it (``ShadingInputs``); by default the scene's material (and
    ``back_material``) for every face; vertex_material: with face_material, each
    vertex's row where no vertex is shared by faces of different rows (a world's
    objects), or None. aovs: names of ``vocabulary.AOVS`` to attach to ``Image.extras``
    (``aovs.py``; none by default, at no cost).
    """
    timings = {} if timings is None else timings
    rd = default_renderer() if renderer is None else renderer
    _check_mesh(mesh)
    s = scene.image.samples
    W, H = scene.image.width, scene.image.height

    cam = CameraMatrices.from_camera(scene.camera, W * s, H * s)
    eye = EyeMesh(mesh.vertices, mesh.faces, mesh.normals, mesh.normal_faces, cam.view)
    lights = eye_space_lights(scene.lights, cam.view)
    shadow = None
    t0 = time.perf_counter()
    if scene.render.shadows != "none":
        # before the camera's raster: a big shadow map's scan runs in a helper thread
        # meanwhile (``Tuning.threaded_map_texels``)
        shadow = scene_visibility(scene, eye.points, eye.faces, lights, rd)
    ts = time.perf_counter()
    xyz = mesh.vertices.T  # (3, n) rows, strided: cheaper than copying them
    clip_matrix = cam.projection @ cam.view
    cull = scene.culls_back_faces
    # a prepared mesh's clusters (from its 3rd frame): whole clusters of back faces left
    # out, and no per-vertex clipping test where their spheres show none is needed
    frame = cluster_frame(mesh.vertices, mesh.faces, clip_matrix, W * s, H * s, cull)
    frags = rasterize(  # (the clip coordinates are the rasterizer's only: freed with it;
        # pooled: fresh pages of a frame's vertices are faulted in again in many frames)
        transform_rows(  # (finite: mesh.check)
            clip_matrix, xyz, 4, out=rd.empty((4, xyz.shape[1])), finite=True
        ).T,
        mesh.faces,
        W * s,
        H * s,
        cull_backfaces=cull,
        renderer=rd,
        faces_checked=True,  # (mesh.check)
        maybe_front=None if frame is None else frame.maybe_front,
        inside=frame is not None and frame.inside,
    )
    rd.trim(W * s * H * s)  # (a big frame: the scan's freed temporaries go back to the OS)
    t1 = time.perf_counter()

    vertex_colors = _vertex_colors(scene, mesh)
    if not materials and not back_materials and scene.back_material is not None:
        materials, back_materials = (scene.material,), (scene.back_material,)
    inputs = ShadingInputs(
        frags,
        eye,
        lights,
        scene.material,
        scene.light_model,
        scene.render,
        materials=materials,
        back_materials=back_materials,
        face_material=face_material,
        vertex_material=vertex_material,
        vertex_colors=vertex_colors,
        color_material=None if vertex_colors is None else scene.color_material,
        shadow=shadow,
    )
    colours = SHADERS[scene.render.shading](inputs)
    if scene.fog is not None:
        colours = apply_fog(colours, _fog_distance(frags, eye), scene.fog)
    pixels, rows = frags.pixels, frags.pixel_rows  # (rows: None, or the map ``_gathered`` uses)
    t2 = time.perf_counter()
    extras = render_aovs(frags, eye, check_aovs(aovs)) if aovs else {}
    # the fragments' planes and the eye-space mesh are not needed to compose: freed first,
    # the image is not added to them at the peak of memory
    del frags, inputs, eye, shadow
    t3 = time.perf_counter()
    rd.trim(W * s * H * s)  # and the shading's, before the image is made beside them
    rgb, mask = _compose(pixels, colours, scene.image.background[:3], W, H, s, rd, rows)
    t4 = time.perf_counter()
    _add(timings, "rasterize", t1 - ts)
    if scene.render.shadows != "none":
        _add(timings, "shadow", ts - t0)
    _add(timings, "shade", (t2 - t1) + (t4 - t3))
    image = Image(rgb=rgb, mask=mask, timings=timings, background=scene.image.background[:3])
    image.extras.update(extras)
    return image


def render_world(
    scene: Scene,
    world: World,
    timings: dict[str, float] | None = None,
    renderer: Renderer | None = None,
    aovs: tuple[str, ...] = (),
) -> Image:
    """Render a ``World`` (prepared meshes placed by their model matrices, each with its
    materials) as ``scene`` describes the view and the lights, to an ``Image``.

    The objects are rasterized once, as one mesh (``World.merged``: N objects cost what one
    mesh of their faces costs), and each face is lit with its object's materials
    (``World.palettes``, rows indexed by ``merged.face_object``). timings, renderer: as
    ``render_mesh``'s; aovs: as ``render_mesh``'s ("face" is the merged mesh's face, whose
    object is ``world.merged.face_object``).
    """
    merged = world.merged
    front, back = world.palettes(scene.material, scene.back_material)
    try:  # render_mesh checks the merged mesh once (not each object: a pass over each)
        return render_mesh(
            scene,
            merged.mesh,
            timings,
            renderer,
            materials=front,
            back_materials=back,
            face_material=merged.face_object if len(front) > 1 else None,
            vertex_material=merged.vertex_object if len(front) > 1 else None,
            aovs=aovs,
        )
    except MeshlightError:
        for o in world.objects:  # a mesh without normals or finite values: named
            _check_mesh(o.mesh)
        raise


def _vertex_colors(scene: Scene, mesh: Mesh) -> np.ndarray | None:
    """The mesh's vertex colours when ``[color_material]`` asks for them (None otherwise);
    a one-line error naming the key when the mesh has none."""
    if scene.color_material is None:
        return None
    if mesh.colors is None:
        where = f"{scene.source}: color_material" if scene.source else "color_material"
        if scene.objects:
            source = "every object's mesh needs them (a built one has none)"
        elif scene.mesh.path is None:
            source = "a built mesh (sphere or surface) has none"
        elif scene.mesh.simplify is not None or scene.mesh.refine_silhouette is not None:
            source = "simplify and refine_silhouette do not carry them"
        else:
            source = f"the file {scene.mesh.path} has none"
        raise MeshlightError(
            f"{where}: needs vertex colours on the mesh ({mesh.name}), and {source}; give "
            "mesh.path a PLY (red green blue) or OBJ (v x y z r g b) with colours, or leave "
            "[color_material] out"
        )
    return mesh.colors


def _fog_distance(frags, eye: EyeMesh) -> np.ndarray:
    """|z_eye| (P,) of the surface point at each covered pixel: the signed eye-space z is
    interpolated (perspective-correct, exact for the plane of the face) and then made
    positive. (Interpolating the vertices' |z| instead is wrong for a face with a corner
    behind the eye, clipped at the near plane: OpenGL permits that per-vertex
    approximation, and Mesa makes it, but the scene format asks for |z_eye| per pixel.)"""
    if len(frags.pixels) == 0:
        return np.zeros(0)
    return np.abs(interpolate(frags, eye.points[:, 2], eye.faces, "perspective"))


def _compose(pixels, colours, background, W: int, H: int, s: int, rd: Renderer, rows=None):
    """Scatter sample colours (P, 3) at flat sample indices ``pixels`` (P,) of the
    (H s, W s) sample grid over the background and box-filter s x s samples per pixel:
    rgb (H, W, 3) float64 and mask (H, W), the covered fraction of each pixel's samples.

    rgb and mask are views of one (H, W, 4) array (rgb, coverage), not contiguous: without
    supersampling written with 4-wide rows (``_gathered``, or ``_scattered`` for images
    of more than ``Tuning.gathered_compose`` pixels); supersampled, the covered samples
    are summed straight into their pixels (bincount, ``_filtered``), so no full-size
    sample buffer is made. The images come from the renderer's memory (``Renderer.empty``;
    a black scattered one from zeroed memory). rows: the
    rasterizer's map of each pixel's row of ``pixels`` (``Fragments.pixel_rows``), or None."""
    bg = np.asarray(background, dtype=np.float64)
    n = H * W
    if s == 1:
        if n > rd.tuning.gathered_compose:
            rgba = _scattered(pixels, colours, bg, n, rd)
        else:
            rgba = _gathered(pixels, colours, bg, n, rd, rows)
        rgba = rgba.reshape(H, W, 4)
        return rgba[..., :3], rgba[..., 3]
    return _filtered(pixels, colours, bg, W, H, s, rd)


def _filtered(pixels, colours, bg, W: int, H: int, s: int, rd: Renderer):
    """``_compose`` of s x s samples a pixel: rgb and mask as views of one (H, W, 4) array
    (rgb, coverage) from the renderer's memory, with the same operations as ever (the
    samples' sums by bincount divided by s^2, plus (1 - mask) background, clamped). Every
    temporary is pooled too, and each channel's weights are widened into one pooled row
    (bincount copies a float32 column afresh): fresh arrays of the samples' size faulted
    their pages in every frame. Compose (CPU min, median) at 512 x 512 x 2 x 2: 23-28 ->
    17-18 ms, 27-32 -> 20 ms; 256 x 256 x 3 x 3: 15.5-16.8 -> 6.3-7.4 ms; 512 x 512 x 4 x 4
    (3 M samples, beyond the pool's requests) unchanged, 50-58 ms."""
    P, n, ss = len(pixels), H * W, float(s * s)
    row, col = rd.empty(P, np.int64), rd.empty(P, np.int64)
    np.divmod(pixels, W * s, out=(row, col))
    pixel = np.floor_divide(row, s, out=row)
    pixel *= W
    pixel += np.floor_divide(col, s, out=col)
    rgba = rd.empty((n, 4))
    mask = rgba[:, 3]
    np.divide(np.bincount(pixel, minlength=n), ss, out=mask)
    weights, uncovered, scratch = rd.empty(P), rd.empty(n), rd.empty(n)
    np.subtract(1.0, mask, out=uncovered)
    for c in range(3):  # (channel by channel: a loop over rows of 3 is 7x slower)
        np.copyto(weights, colours[:, c])
        channel = rgba[:, c]
        np.divide(np.bincount(pixel, weights=weights, minlength=n), ss, out=channel)
        channel += np.multiply(uncovered, bg[c], out=scratch)  # (rgb + (1 - mask) bg)
        np.clip(channel, 0.0, 1.0, out=channel)
    rgba = rgba.reshape(H, W, 4)
    return rgba[..., :3], rgba[..., 3]


def _gathered(pixels, colours, bg, n: int, rd: Renderer, row=None) -> np.ndarray:
    """The (n, 4) image of rows (r, g, b, coverage): the colours (P, 3) at ``pixels`` (P,)
    over the background ``bg`` (3,), by one gather: every pixel's row in a palette of the
    P colours and the background (row P), so the image is written once, in order. row:
    that map (n,) intp if the rasterizer made it already, or None."""
    P = len(pixels)
    if row is None:
        row = rd.empty(n, np.intp)  # (take converts other index types in a temporary)
        row.fill(P)
        row[pixels] = rd.iota(P)
    # rows of 4: one gather of 32-byte rows writes rgb and mask at once, 2.4-3x faster than
    # gathering 3-wide rows (and then the mask apart)
    palette = rd.empty((P + 1, 4))
    for c in range(3):
        palette[:P, c] = colours[:, c]
    palette[:P, 3] = 1.0
    palette[P, :3] = bg
    palette[P, 3] = 0.0
    rgba = rd.empty((n, 4))
    # as 32-byte opaque items (np.void): a plain copy per row ("clip": rows are valid)
    _rows(palette).take(row, out=_rows(rgba), mode="clip")
    return rgba


def _scattered(pixels, colours, bg, n: int, rd: Renderer) -> np.ndarray:
    """``_gathered``'s image, by filling it with the background and scattering the colours
    into it, ``Tuning.pixel_chunk`` at a time: no row map (8 bytes a pixel) or palette (32
    bytes a covered one) as big as the image, which for a big image are fresh memory every
    frame (page faults; measured 0.82x the gather's time at 2048 x 2048, 1.4x at 512 x 512)
    and would add to the peak."""
    if bg.any() or np.signbit(bg).any():
        rgba = rd.empty((n, 4))
        rgba[0, :3] = bg
        rgba[0, 3] = 0.0
        image = _rows(rgba)
        image.fill(image[0])
    else:  # black (+0.0): calloc'd, the OS's zeroed fresh pages are the background,
        # where a fill writes them once more (an image this big is fresh memory every
        # frame: beyond the pool's requests; 2048 x 2048 scatter 25-32 instead of 45-48 ms)
        rgba = np.zeros((n, 4))
        image = _rows(rgba)
    P = len(pixels)
    step = max(1, min(rd.tuning.pixel_chunk, P))
    palette = rd.empty((step, 4))
    palette[:, 3] = 1.0
    for s0 in range(0, P, step):
        k = min(step, P - s0)
        for c in range(3):
            palette[:k, c] = colours[s0 : s0 + k, c]
        # (put, "clip": the pixels are valid; the scatter alone of 2.9 M 32-byte items into
        # a 2048 x 2048 image took 30 ms instead of an indexed assignment's 57, the whole
        # compose 55-80 instead of 66-107 ms, min-median of 16 alternated, load ~4)
        image.put(pixels[s0 : s0 + k], _rows(palette[:k]), mode="clip")
    return rgba


def _rows(a: np.ndarray) -> np.ndarray:
    """A C-contiguous (k, 4) float64 array as (k,) 32-byte void items (a view)."""
    return a.view(_ROW).reshape(len(a))


_ROW = np.dtype((np.void, 32))  # (made once: made per call, it was 5 of the view's 6.5 us)
