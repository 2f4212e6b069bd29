"""Assembly: from a scene to its mesh, and the one-call ``render``.

``build_mesh`` builds the sphere, surface, plane or box or loads ``mesh.path`` and
simplifies it if asked; ``prepare_mesh`` adds normals and refines the silhouette for the
scene's view; ``build_world`` does both for every object of the scene (``[[objects]]``, or
the one of ``[mesh]``) and places them (``meshlight.renderer.world.World``); ``render``
builds the world (unless given a mesh or a world) and hands it to the renderer
(``meshlight.renderer.pipeline.render_world``), or renders a mesh alone in the default scene
with the camera fitted to it (``fit_camera``); ``raycast`` casts rays on a scene's prepared
mesh (or on meshes) through ``meshlight.renderer.raycast``. This is the floor above
geometry, io and the renderer: it imports all three, and nothing below imports it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from .camera import CameraMatrices
from .errors import MeshlightError
from .geometry.normals import compute_normals
from .geometry.primitives import box, plane
from .geometry.scale import safe_exponent, scaled
from .geometry.silhouette import refine_silhouette
from .geometry.simplify import simplify
from .geometry.sphere import sphere
from .geometry.surfaces import surface
from .io import load_mesh
from .memory import DEFAULT_MAX_SAMPLES, check_image
from .mesh import Mesh, as_array, as_mesh
from .renderer.aovs import check_aovs
from .renderer.context import Renderer
from .renderer.image import Image
from .renderer.pipeline import render_world
from .renderer.raycast import Hits, RayScene
from .renderer.raycast import raycast as raycast_meshes
from .renderer.world import World, WorldObject
from .scene import MeshSpec, Scene


def build_mesh(
    scene: Scene,
    timings: dict[str, float] | None = None,
    spec: MeshSpec | None = None,
    key: str = "mesh",
) -> tuple[Mesh, Mesh | None]:
    """(mesh, original): the sphere or surface (``mesh.surface``: ellipsoid, torus) built or
    the file loaded, simplified if asked; original is the loaded file's mesh before
    simplifying (None for built meshes and unsimplified files). Without normals, except a
    plane's or a box's (their flat ones, which ``normals = "exact"`` keeps). Records "build"
    seconds in ``timings``. spec: another ``[mesh]`` table of the scene (an object's), at
    scene key ``key`` (for messages)."""
    timings = {} if timings is None else timings
    spec = scene.mesh if spec is None else spec
    if spec.path is not None:
        t0 = time.perf_counter()
        try:
            mesh = load_mesh(spec.path)
        except MeshlightError as e:  # say which scene key named the file
            raise MeshlightError(f"{_where(scene, key)}.path: {e}") from e
    elif spec.plane is not None:
        t0 = time.perf_counter()
        mesh = plane(spec.plane.size, spec.plane.subdivisions)
    elif spec.box is not None:
        t0 = time.perf_counter()
        mesh = box(spec.box.size, spec.box.subdivisions)
    elif spec.surface is not None:
        t0 = time.perf_counter()
        mesh = surface(spec.surface.kind, **spec.surface.build_arguments())
    else:
        s = spec.sphere
        t0 = time.perf_counter()
        if s.base == "uv":
            mesh = sphere("uv", stacks=s.stacks, slices=s.slices, radius=s.radius)
        else:
            mesh = sphere(s.base, level=s.level, frequency=s.frequency, radius=s.radius)
    original = None
    if spec.simplify is not None:
        s = spec.simplify
        original = mesh if spec.path is not None else None
        try:
            mesh = simplify(
                mesh,
                faces=s.faces,
                ratio=s.ratio,
                method=s.method,
                preserve_border=s.preserve_border,
            ).mesh
        except MeshlightError as e:  # say which scene key asked for it
            problem = str(e).removeprefix("simplify: ")
            raise MeshlightError(f"{_where(scene, key)}.simplify: {problem}") from e
    _add(timings, "build", time.perf_counter() - t0)
    return mesh, original


def _where(scene: Scene, key: str) -> str:
    """The file and scene key of a ``[mesh]`` table, for messages: ``scene.toml: mesh``."""
    return f"{scene.source}: {key}" if scene.source else key


def prepare_mesh(
    scene: Scene,
    timings: dict[str, float] | None = None,
    built: tuple[Mesh, Mesh | None] | None = None,
    spec: MeshSpec | None = None,
    key: str = "mesh",
    model=None,
    max_faces: int = 2**24,
    progress: Callable[[int, int], None] | None = None,
) -> Mesh:
    """The scene's mesh with normals, ready to render (of a one-object scene: a scene of
    ``[[objects]]`` is ``build_world``'s), its arrays read-only (``Mesh.frozen``: renders
    check its values once, not every frame).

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
    spec, key: an object's ``[mesh]`` table and its scene key instead of the scene's;
    model: its (4, 4) object -> world matrix (the view it is refined for).
    max_faces, progress: for the refinement (``refine_silhouette``: it refuses, before a pass
    allocates anything, to grow past max_faces or the memory available; progress(pass,
    max_passes) before every pass).
    """
    timings = {} if timings is None else timings
    if spec is None:
        if scene.objects:
            raise MeshlightError(
                f"{scene.source or 'scene'}: the scene has {len(scene.objects)} objects "
                "([[objects]]); build them with meshlight.assembly.build_world"
            )
        spec = scene.mesh
    mesh, original = build_mesh(scene, timings, spec, key) if built is None else built
    if spec.flat_source is not None and spec.normals == "exact":
        return mesh.frozen()  # a plane's or a box's own flat normals
    creased = spec.crease_angle < 180.0 and spec.normals not in ("exact", "file")
    t0 = time.perf_counter()
    smooth_angle = 180.0 if spec.refine_silhouette is not None else spec.crease_angle
    mesh = compute_normals(mesh, spec.normals, crease_angle_deg=smooth_angle)
    if spec.refine_silhouette is not None and original is not None:
        original = compute_normals(original, spec.normals, crease_angle_deg=spec.crease_angle)
    _add(timings, "normals", time.perf_counter() - t0)
    if spec.refine_silhouette is None:
        return mesh.frozen()
    t0 = time.perf_counter()
    camera = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    if model is not None:
        camera = camera.placed(model)
    mesh = refine_silhouette(
        mesh,
        camera,
        max_error_px=spec.refine_silhouette.max_error_px,
        surface=original,
        max_faces=max_faces,
        progress=progress,
    )
    _add(timings, "build", time.perf_counter() - t0)
    if creased:
        t0 = time.perf_counter()
        mesh = compute_normals(mesh, spec.normals, crease_angle_deg=spec.crease_angle)
        _add(timings, "normals", time.perf_counter() - t0)
    return mesh.frozen()


def build_world(scene: Scene, timings: dict[str, float] | None = None) -> World:
    """The scene's objects, each prepared as ``prepare_mesh`` prepares a mesh (refined for
    the scene's view of it where it asks), placed by its model matrix, with its materials:
    a ``World`` (one object for a scene of ``[mesh]``, its mesh as ``prepare_mesh`` gives
    it, placed as it is, in the scene's materials)."""
    if not scene.objects:
        return World((WorldObject(prepare_mesh(scene, timings)),))
    objects = []
    for i, o in enumerate(scene.objects):
        key = f"objects[{i}]"
        model = o.model
        placed = None if np.array_equal(model, np.eye(4)) else model
        mesh = prepare_mesh(scene, timings, spec=o.mesh, key=f"{key}.mesh", model=placed)
        objects.append(WorldObject(mesh, model, o.material, o.back_material, o.name or key))
    return World(tuple(objects))


def render(
    scene,
    mesh=None,
    timings: dict[str, float] | None = None,
    renderer: Renderer | None = None,
    max_samples: int = DEFAULT_MAX_SAMPLES,
    aovs: Sequence[str] = (),
) -> Image:
    """Render ``scene`` to an ``Image``; or, given a mesh alone (``render(mesh)``, a Mesh
    or a ``trimesh.Trimesh``), render it in the default scene with the camera fitted to it
    (``fit_camera(default_scene(), mesh)``): no window, no OpenGL.

    mesh: a mesh (Mesh or trimesh) to render instead of the scene's objects, in the scene's
    materials; one without normals gets the scene's (``mesh.normals`` weighting,
    ``mesh.crease_angle``); or a ``World`` (default: ``build_world(scene)``).
    timings: a dict to record seconds per stage in (also returned as ``Image.timings``):
    "build", "normals" (when the mesh is prepared here), "rasterize" (transform, clipping,
    culling, rasterization) and "shade" (lighting, fog, filtering); with
    ``render.method = "raytrace"`` (``meshlight.renderer.raytrace``) "build" includes the
    BVH, and "trace" replaces "rasterize".
    renderer: the ``meshlight.renderer.context.Renderer`` whose memory and tuning to use
    (None: the default renderer).
    max_samples: the most samples (width x height x samples^2) to render; a larger image,
    or one predicted not to fit in the memory available, is refused (MeshlightError) before
    the mesh is built (``meshlight.memory.check_image``).
    aovs: outputs besides the colours to attach to ``Image.extras``, names of
    ``vocabulary.AOVS``: "depth", "normal", "face" (``meshlight.renderer.aovs`` defines
    them); none by default, at no cost.
    """
    aovs = check_aovs(aovs)  # a bad name before any work
    if renderer is not None and not isinstance(renderer, Renderer):
        raise MeshlightError(
            f"render: renderer must be a meshlight Renderer, got {type(renderer).__name__}"
        )
    if isinstance(max_samples, bool) or not (
        isinstance(max_samples, (int, float, np.integer, np.floating)) and max_samples > 0
    ):  # (a text or None failed deep in check_image: "'<=' not supported")
        raise MeshlightError(
            "render: max_samples must be a number of samples > 0 (math.inf: no limit), got "
            f"{max_samples!r}"
        )
    if timings is not None and not isinstance(timings, dict):
        raise MeshlightError(
            f"render: timings must be a dict (seconds per stage go in it), got "
            f"{type(timings).__name__}"
        )
    if not isinstance(scene, Scene):
        if isinstance(scene, (str, os.PathLike)):
            raise MeshlightError(
                f"render: {scene} is a path, not a Scene or a mesh; read it first: "
                "render(Scene.from_toml(path)), or render(load_mesh(path))"
            )
        if mesh is not None:
            raise MeshlightError("render: give a Scene (and a mesh to render in it), or a mesh")
        mesh = as_mesh(scene)
        scene = fit_camera(default_scene(), mesh)
    im = scene.image
    check_image(im.width, im.height, im.samples, max_samples)
    if aovs and scene.render.method == "raytrace":
        raise MeshlightError(
            "aovs: depth, normal and face come from the rasterizer; render.method = "
            "'raytrace' has none"
        )
    timings = {} if timings is None else timings
    if mesh is None:
        world = build_world(scene, timings)
    elif isinstance(mesh, World):
        world = mesh
    else:
        mesh = as_mesh(mesh)
        if mesh.normals is None:
            t0 = time.perf_counter()
            spec = scene.mesh
            mesh = compute_normals(mesh, spec.normals, crease_angle_deg=spec.crease_angle)
            _add(timings, "normals", time.perf_counter() - t0)
        world = World.of(mesh, snapshot=False)  # (made for this frame alone)
    if scene.render.method == "raytrace":
        from .renderer.raytrace import render_raytrace

        return render_raytrace(scene, world, timings)
    return render_world(scene, world, timings, renderer, aovs=aovs)


def default_scene() -> Scene:
    """The default scene (``data/scenes/default.toml``, the one ``meshlight shade`` starts
    from: a unit sphere seen from 4 units at 512 x 512, one white directional light)."""
    from .data import example_path

    return Scene.from_toml(example_path("scenes/default.toml")).replace(source=None)


FIT_DISTANCE = 4.0
"""Bounding radii from the eye to the centre at fovy 30 (the default scene's unit sphere)."""


def fit_camera(scene: Scene, mesh) -> Scene:
    """``scene`` with its camera aimed at ``mesh`` the way the default scene frames the
    unit sphere.

    mesh: a Mesh or trimesh (the vertices its faces use count) or vertices (n, 3). The
    target is the centre of their bounding box; the eye looks at it along the scene's
    viewing direction (eye - target) with its up and fovy, from the distance at which the
    bounding sphere (radius to the farthest vertex) fills the narrower image side as the
    unit sphere fills the default view: ``FIT_DISTANCE`` radii at fovy 30, scaled by
    sin(15 deg) / sin(half the narrower field of view). near and far are distance / 40 and
    distance x 25 (the default's 0.1 and 100 at distance 4). Measured at a power-of-two
    scale, so a mesh 1e-200 across frames too; MeshlightError when the mesh has no
    vertices, they coincide, or the camera would leave float64 or the scene's bound on
    camera coordinates (``scene.tables.MAX_COORDINATE``, 1e15: a mesh over about 1e14
    across).
    """
    if isinstance(mesh, np.ndarray):
        if mesh.ndim != 2 or mesh.shape[1] != 3:
            raise MeshlightError(f"fit camera: vertices must have shape (n, 3), got {mesh.shape}")
        V = as_array(mesh, False, "fit camera: vertices")  # (text, booleans: refused)
    else:
        m = as_mesh(mesh)
        V = m.vertices[np.unique(m.faces)] if m.n_faces else m.vertices
    if len(V) == 0:
        raise MeshlightError("fit camera: the mesh has no vertices to aim the camera at")
    if not np.isfinite(V).all():
        raise MeshlightError("fit camera: some vertices are NaN or infinite; repair them first")
    k = safe_exponent(V)  # squares neither over- nor underflow (exact, scaled back)
    V = scaled(V, k)
    centre = (V.min(axis=0) + V.max(axis=0)) / 2
    radius = float(np.linalg.norm(V - centre, axis=1).max())
    if radius == 0.0:
        raise MeshlightError("fit camera: all the mesh's vertices coincide; nothing to frame")
    cam = scene.camera
    half = np.radians(cam.fovy) / 2.0
    aspect = scene.image.width / scene.image.height
    if aspect < 1.0:  # the narrower side is the width
        half = np.arctan(np.tan(half) * aspect)
    distance = FIT_DISTANCE * radius * (np.sin(np.radians(15.0)) / np.sin(half))
    view = np.subtract(cam.eye, cam.target)
    eye = centre + view / np.linalg.norm(view) * distance
    eye, centre, distance = scaled(eye, -k), scaled(centre, -k), float(scaled(distance, -k))
    if not (np.isfinite(eye).all() and 0.0 < distance / 40.0 and distance * 25.0 < np.inf):
        raise MeshlightError(
            "fit camera: the mesh is too large or too small to frame in float64 (its "
            f"bounding sphere's radius is {float(scaled(radius, -k)):.3g}); scale it towards 1"
        )
    camera = {
        "eye": eye.tolist(),
        "target": centre.tolist(),
        "up": list(cam.up),
        "fovy": cam.fovy,
        "near": distance / 40.0,
        "far": distance * 25.0,
    }
    return scene.with_overrides({"camera": camera}, origin="fit camera")


def raycast(
    target: Scene | Mesh | Sequence[Mesh] | RayScene, origins, directions, **options
) -> Hits:
    """The nearest hit of every ray on a scene's mesh, a mesh (Mesh or ``trimesh.Trimesh``),
    several meshes or a built ``RayScene`` (Intel Embree's BVH;
    ``meshlight.renderer.raycast`` states the conventions).

    A ``Scene`` is first prepared as ``render`` prepares it (``build_world``: built or
    loaded, simplified, normals, silhouette refined for its camera). origins, directions:
    (..., 3) arrays broadcasting together; options: ``t_min``, ``t_max`` (world units along
    the normalised direction), ``precise`` (float64 distances and weights). Returns ``Hits``
    (distance, object, face, barycentric) with the rays' leading shape. Needs the ray engine:
    ``pip install "meshlight[ray]"``.
    """
    if isinstance(target, Scene):
        target = build_world(target).world_meshes if target.objects else prepare_mesh(target)
    return raycast_meshes(target, origins, directions, **options)


def _add(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[stage] = timings.get(stage, 0.0) + seconds
