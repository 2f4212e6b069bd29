"""Measuring one row of the tessellation study (in a worker process): the row functions the
study's row kinds name (``study_spec.ROW_FUNCTIONS``).

Each is ``function(task: dict, deadline) -> values`` (``runner.run_task`` makes the row
record around it; ``deadline.check()`` between stages raises when the row passes its time
limit). ``values`` is a flat dict of the row's columns (``rows.py``); the row's images may
come back under ``"_images"`` (name -> uint8 pixels, which the driver writes as PNG).

- ``render_row``: the real row. prepare_mesh (``repeats`` times, each timed; the rows of one
  mesh, which follow each other, share it) -> render (``repeats`` times; per-stage median
  times), the exact reference (or a Loop surface's limit reference), every metric
  (analysis.metrics.compare), mesh counts, edge lengths, quality and the vertex normals'
  angle from the exact ones (``normal_error_mean_deg``, ``normal_error_max_deg``). Each
  worker process does one untimed warm-up render first.
- ``synthetic_row``: a cheap deterministic stand-in for testing the runner machinery
  (executors, resume, failures, charts, report) without the renderer: it sleeps
  ``synthetic.sleep`` seconds and returns numbers computed from the row's parameters that
  follow the theoretical convergence laws (flat order 1, Gouraud and Phong order 2 in h;
  silhouette R_px (1 - cos(t/2))). ``synthetic.fail_level`` raises, ``synthetic.hang_level``
  hangs.
"""

from __future__ import annotations

import hashlib
import json
import math
import statistics
import time
from functools import cache
from typing import Any

import numpy as np

from ..errors import MeshlightError
from .behind import later
from .rows import BAND_MAP_FULL_SCALE, METRICS, STAGES

_warmed = False

#: synthetic rows: RMS error ~ scale h^order per shading mode (other modes: Phong's law)
_SYNTHETIC_LAWS = {"flat": (1.0, 40.0), "gouraud": (2.0, 30.0), "phong": (2.0, 10.0)}


_BASE_FACES = {"tetrahedron": 4, "octahedron": 8, "icosahedron": 20}


def sphere_counts(params: dict[str, Any]) -> tuple[int, int, int]:
    """(V, E, F) of the sphere a row's parameters describe (closed genus-0 triangle mesh;
    geometry.sphere.predict_sphere says the same, but importing it costs a synthetic row
    more than its time limit in tests). A torus (genus 1: V = F / 2) has 2 stacks slices
    faces on its UV grid, a lattice about slices^2 / 2 (a synthetic row's stand-in); a Loop
    surface's rows count as an icosahedron's levels."""
    if str(params.get("surface") or "sphere").startswith("torus"):
        if params["base"] == "uv":
            f = 2 * params["stacks"] * params["slices"]
        else:
            f = 2 * params["slices"] * max(3, params["slices"] // 4)
        return f // 2, 3 * f // 2, f
    if params["base"] == "loop":
        f = 20 * 4 ** params["level"]
    elif params["base"] == "uv":
        f = 2 * params["slices"] * (params["stacks"] - 1)
    else:
        n = 2 ** params["level"] if params["level"] is not None else params["frequency"]
        f = _BASE_FACES[params["base"]] * n * n
    return f // 2 + 2, 3 * f // 2, f


def synthetic_row(task: dict[str, Any], deadline) -> dict[str, Any]:
    """Deterministic numbers from the parameters alone (see the module docstring)."""
    p, syn = task["params"], task["synthetic"]
    level = p["level"]
    if level is not None and level == syn.get("hang_level"):
        time.sleep(3600.0)
    time.sleep(float(syn.get("sleep", 0.0)))
    deadline.check()
    if level is not None and level == syn.get("fail_level"):
        raise RuntimeError(f"synthetic failure at level {level}")
    v, e, f = sphere_counts(p)
    h = math.sqrt(4 * math.pi / f * 4 / math.sqrt(3))  # equilateral faces covering the sphere
    order, scale = _SYNTHETIC_LAWS.get(p["shading"], _SYNTHETIC_LAWS["phong"])
    if p["normals"] in ("uniform", "area", "angle") and p["base"] != "octahedron":
        scale *= 1.5
    radius_px = 0.5 * p["size"] * 0.9
    sil = radius_px * (1 - math.cos(h / 2))
    rms = scale * h**order
    return {
        "n_vertices": v,
        "n_edges": e,
        "n_faces": f,
        "edge_mean": h,
        "edge_max": 1.2 * h,
        "radius": 1.0,
        "radius_px": radius_px,
        **{f"time_{s}": 1e-7 * f * (i + 1) for i, s in enumerate(STAGES)},
        "time_total": 1e-7 * f * 10,
        METRICS["rms"]: rms,
        METRICS["p99"]: 2.5 * rms,
        METRICS["max"]: 4 * rms,
        METRICS["sbc"]: 0.5 * scale / 40 * h ** (order - 0.5),
        METRICS["silhouette"]: sil,
        METRICS["silhouette_max"]: 2 * sil,
    }


def render_row(task: dict[str, Any], deadline) -> dict[str, Any]:
    """The real row: timings (median of repeats), counts, quality, every metric, images.

    A Loop surface's row (base "loop") renders its control mesh (``mesh.path``) after
    ``level`` Loop subdivisions (timed in "build") against the Loop limit surface
    (``render_limit_reference``); the others against the exact surface (``render_reference``).
    A scene of ``[[objects]]`` renders its world (``build_world``) against the exact
    reference of its objects (its mesh files, which have none, drawn there as their finest
    mesh: ``_finest_meshes``); counts and quality are of every object's faces together.
    """
    from ..assembly import build_world, prepare_mesh, render
    from ..scene import Scene

    global _warmed
    scene = Scene.from_dict(task["scene"], base_dir=task["base_dir"], source=task["source"])
    params = task["params"]
    loop_levels = params["level"] if params.get("base") == "loop" else None

    def prepared(timings=None):
        if scene.objects:
            return build_world(scene, timings)
        if loop_levels is None:
            return prepare_mesh(scene, timings)
        return prepare_mesh(scene, timings, built=_loop_built(scene, loop_levels, timings))

    if not _warmed:  # first row of this process: load code paths and caches, untimed
        render(scene, prepared())
        _warmed = True
        deadline.check()
    if scene.objects:  # a World keeps what it derives (merged meshes): prepared every repeat
        preparations = None
    else:
        preparations = _prepared_meshes(task, prepared, deadline)
    times: dict[str, list[float]] = {s: [] for s in STAGES}
    compared = None
    for i in range(task["repeats"]):
        timings: dict[str, float] = {}
        if preparations is None:
            mesh = prepared(timings)
        else:
            mesh, prep_timings = preparations
            timings.update(prep_timings[i % len(prep_timings)])
        image = render(scene, mesh, timings)
        got = {**image.timings, **timings}
        missing = [s for s in STAGES if s not in got]
        if missing:
            raise MeshlightError(f"the render pipeline did not time stage(s) {missing}")
        for s in STAGES:
            times[s].append(float(got[s]))
        deadline.check()
        if compared is None:  # every repeat renders these pixels: compared while the rest run
            reference, arrays = _reference(scene, task["scene"], loop_levels is not None)
            deadline.check()
            compared = _compared(image, reference, arrays, scene, params["ppd"], task["images"])
            # (a scene of objects: every object's faces, in world coordinates)
            measured = _measured(scene, mesh.merged.mesh if scene.objects else mesh)
    metrics, images = compared()
    q, normal_error = measured()
    out: dict[str, Any] = {
        "n_vertices": q["vertices"],
        "n_edges": q["edges"],
        "n_faces": q["faces"],
        "edge_mean": q["edge_length_mean"],
        "edge_max": q["edge_length_max"],
        "radius": _radius(scene),
        **normal_error,
    }
    for s in STAGES:
        out[f"time_{s}"] = statistics.median(times[s])
    out["time_total"] = sum(out[f"time_{s}"] for s in STAGES)
    out.update({k: _scalar(v) for k, v in metrics.items() if not k.startswith("_")})
    out.update({f"q_{k}": _scalar(v) for k, v in _flatten(q).items() if k != "name"})
    if task["images"]:
        out["_images"] = images
    return out


#: the latest rows' metrics and images by what they are computed from: (digest of the
#: image's colours and coverage and of the viewing numbers, the reference, (metrics,
#: 8-bit images)).
#: About half the default study's rows render an image another row of the same level
#: rendered (flat shading does not read the normals weighting; a refinement that splits
#: nothing leaves the mesh as it was): their metrics are the same function of the same
#: arrays. A level's rows (24) are kept.
_COMPARED: list[tuple[bytes, Any, tuple[dict[str, Any], dict[str, np.ndarray]]]] = []
_KEEP_COMPARED = 24


def _compared(image, reference, arrays, scene, ppd: float, images: bool):
    """The function giving (metrics, the 8-bit image and band map if ``images``, else {}):
    ``metrics.start_compare`` and ``_row_images``, computed again only for an image (or
    reference) none of the latest rows had. Where this worker has cores to spare
    (``sbc.FILTER_THREADS``) the image's digest, and for a new image the luminance, the
    filterings and the shading error, most of a comparison's work, are queued at once on
    a thread of their own (``behind.later``), while the caller renders the row's other timed
    repeats on its core: the second core idled through the renders, and the row then
    digested its image and waited for its filterings."""
    from . import sbc

    if sbc.FILTER_THREADS <= 1:
        return _begin_compare(image, reference, arrays, scene, ppd, images, False)
    _import_for_behind()
    begun = later(lambda: _begin_compare(image, reference, arrays, scene, ppd, images, True))
    return lambda: begun()()


def _begin_compare(image, reference, arrays, scene, ppd: float, images: bool, behind: bool):
    """``_compared``'s function: the kept values, or the comparison begun (``behind``: its
    work queued, ``metrics.start_compare``)."""
    from .metrics import start_compare

    key = digest(image.rgb, image.mask)
    key += repr((float(ppd), scene.image.samples, scene.image.width, images)).encode()
    for k, ref, (metrics, pixels) in _COMPARED:
        if k == key and ref is reference:
            return lambda metrics=metrics, pixels=pixels: (dict(metrics), dict(pixels))
    finish = start_compare(
        image, reference, scene, ppd=ppd, silhouette=_silhouette, arrays=arrays, behind=behind
    )

    def result():
        metrics, bands = finish()
        pixels = _row_images(image, bands) if images else {}
        _COMPARED.append((key, reference, (metrics, pixels)))
        del _COMPARED[:-_KEEP_COMPARED]
        return dict(metrics), dict(pixels)

    return result


def _measured(scene, mesh):
    """The function giving (``_quality(mesh)``, ``_normal_error(scene, mesh)``), queued as
    ``_compared``'s work is where the worker has cores to spare: a new mesh's quality was
    about 11 ms of its first row."""
    from . import sbc

    def both():
        return _quality(mesh), _normal_error(scene, mesh)

    if sbc.FILTER_THREADS <= 1:
        return both
    _import_for_behind()
    return later(both)


@cache
def _import_for_behind() -> None:
    """Import here (the row's thread) every module the work queued behind it imports where
    it runs, before it is queued: two threads importing at once can deadlock on the
    modules' import locks (importlib's _DeadlockError failed a row of a loaded machine's
    study once). Done once."""
    import scipy.fft  # noqa: F401  (sbc.dog_filter)
    import scipy.ndimage  # noqa: F401  (metrics: highlight, labels)
    import scipy.sparse.csgraph  # noqa: F401  (geometry.topology, for the quality)
    import scipy.spatial  # noqa: F401  (renderer.outline, the silhouette error)

    from ..geometry import quality  # noqa: F401
    from ..renderer import outline  # noqa: F401
    from . import metrics, sbc  # noqa: F401


#: the latest prepared mesh: (its key, (mesh, the timings of each of its preparations)).
#: The rows of one tessellation differ only in shading and reflection, which the prepared
#: mesh does not depend on, and follow each other: preparing it for each of them again
#: measured the same stages of the same mesh again (about a fifth of a row).
_PREPARED: list[tuple[str, tuple[Any, list[dict[str, float]]]]] = []


def _prepared_meshes(task: dict[str, Any], prepare, deadline):
    """(mesh, [timings of each preparation]): the row's prepared mesh, prepared and timed
    ``task["repeats"]`` times (``prepare(timings) -> mesh``) unless the latest row's was the
    same (its scene equal but for the shading mode and the reflection model)."""
    scene = dict(task["scene"])
    scene["render"] = {
        k: v for k, v in scene.get("render", {}).items() if k not in ("shading", "reflection")
    }
    loop = (task["params"].get("base"), task["params"].get("level"))  # not in a Loop row's scene
    key = json.dumps([scene, task["base_dir"], loop], sort_keys=True, default=str)
    if not _PREPARED or _PREPARED[0][0] != key:
        runs = []
        for _ in range(task["repeats"]):
            timings: dict[str, float] = {}
            mesh = prepare(timings)
            runs.append(timings)
            deadline.check()
        _PREPARED[:] = [(key, (mesh, runs))]
    return _PREPARED[0][1]


#: the latest mesh's quality: (the mesh, digest of the mesh, quality). The rows of one
#: tessellation differ only in shading and reflection and follow each other: they measure
#: the same mesh, mostly the very object ``_PREPARED`` keeps (only read), which is then not
#: digested again (0.5-1 ms a row at levels 4-5).
_QUALITY: list[tuple[Any, bytes, dict[str, Any]]] = []


def _quality(mesh) -> dict[str, Any]:
    """``geometry.quality.quality(mesh)``, computed again only for a mesh that differs."""
    from ..geometry.quality import quality

    if _QUALITY and _QUALITY[0][0] is mesh:
        return _QUALITY[0][2]
    key = digest(mesh.vertices, mesh.faces, mesh.normals, mesh.normal_faces, mesh.colors)
    key += repr((mesh.surface, mesh.name)).encode()
    q = _QUALITY[0][2] if _QUALITY and _QUALITY[0][1] == key else quality(mesh)
    _QUALITY[:] = [(mesh, key, q)]
    return q


#: the latest coverages' silhouette errors: (digest of the mask and samples, outline, values).
#: Coverage does not depend on the shading mode or the reflection model; the references of
#: the reflection models alternate row by row (two outlines), hence a few entries.
_SILHOUETTES: list[tuple[bytes, Any, dict[str, float]]] = []
_KEEP_SILHOUETTES = 4


def _silhouette(mask: np.ndarray, outline, samples: int) -> dict[str, float]:
    """``metrics.silhouette_error``, computed again only for another mask or outline (the
    outline is kept, so ``is`` tells it apart)."""
    from .metrics import silhouette_error

    key = digest(np.asarray(mask)) + str(samples).encode()
    for k, o, values in _SILHOUETTES:
        if k == key and o is outline:
            return dict(values)
    values = silhouette_error(mask, outline, samples)
    _SILHOUETTES.append((key, outline, values))
    del _SILHOUETTES[:-_KEEP_SILHOUETTES]
    return dict(values)


def digest(*arrays: np.ndarray | None) -> bytes:
    """A digest of arrays' dtypes, shapes and contents (None counts): equal arrays, equal
    digests."""
    h = hashlib.sha256()  # (SHA extensions: twice as fast as blake2b on a row's image)
    for a in arrays:
        if a is None:
            h.update(b"none")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.data)
    return h.digest()


def _loop_built(scene, levels: int, timings: dict[str, float] | None = None):
    """``build_mesh`` of a Loop surface's row: the control mesh (``mesh.path``, simplified
    if the scene asks) after ``levels`` Loop subdivisions; the file's mesh as the original
    (the surface a silhouette refinement projects onto)."""
    from ..assembly import build_mesh
    from ..geometry.subdivide import subdivide_loop

    timings = {} if timings is None else timings
    mesh, original = build_mesh(scene, timings)
    t0 = time.perf_counter()
    finer = subdivide_loop(mesh, levels=levels) if levels else mesh
    timings["build"] = timings.get("build", 0.0) + time.perf_counter() - t0
    return finer, original


#: references kept per worker process: rows differing only in shading, normals or a mesh
#: variant share one (at most this many kept, the latest used)
_REFERENCES: dict[str, Any] = {}
_KEEP_REFERENCES = 8


def _reference(scene, table: dict[str, Any], loop: bool):
    """(the row's reference image, its ``metrics.ReferenceArrays``): the exact surface's ray
    cast, or the Loop limit surface's render; computed once per worker for every scene it
    is the same for (all but the mesh's tessellation, normals, variants and the shading
    mode), and so are the arrays the metrics derive from it (its luminance: a pow per
    channel and pixel)."""
    from ..renderer.reference import render_limit_reference, render_reference
    from .metrics import ReferenceArrays

    mesh = table.get("mesh", {})
    source = {k: mesh[k] for k in ("sphere", "surface", "path") if k in mesh}
    for tess in ("base", "level", "frequency", "stacks", "slices"):
        for k in ("sphere", "surface"):
            if isinstance(source.get(k), dict):
                source[k] = {a: b for a, b in source[k].items() if a != tess}
    render_table = {k: v for k, v in table.get("render", {}).items() if k != "shading"}
    key = json.dumps({**table, "mesh": source, "render": render_table}, sort_keys=True, default=str)
    if key not in _REFERENCES:
        if loop:
            from ..io import load_mesh

            ref = render_limit_reference(scene, load_mesh(scene.mesh.path))
        else:
            ref = render_reference(scene, meshes=_finest_meshes(scene))
        if len(_REFERENCES) >= _KEEP_REFERENCES:
            _REFERENCES.pop(next(iter(_REFERENCES)))
        _REFERENCES[key] = (ref, ReferenceArrays.of(ref))
    else:
        _REFERENCES[key] = _REFERENCES.pop(key)  # the latest used stays
    return _REFERENCES[key]


def _finest_meshes(scene) -> dict[int, Any] | None:
    """{object index: Mesh} of a scene's objects with no exact reference (mesh files), for
    the reference to draw them as: the file's mesh unsimplified, with the scene's normals
    (and its silhouette refinement, if asked). None for a scene of ``[mesh]``."""
    if not scene.objects:
        return None
    from dataclasses import replace

    from ..assembly import prepare_mesh
    from ..renderer.reference import inexact_objects

    out = {}
    for i, _ in inexact_objects(scene):
        o = scene.objects[i]
        spec = replace(o.mesh, simplify=None)
        placed = None if np.array_equal(o.model, np.eye(4)) else o.model
        out[i] = prepare_mesh(scene, spec=spec, key=f"objects[{i}].mesh", model=placed)
    return out


#: the latest normal errors: (the mesh, its scene's mesh table, the values): the rows of one
#: tessellation share the prepared mesh (``_QUALITY``; about 1 ms a row at level 5)
_NORMAL_ERRORS: list[tuple[Any, Any, dict[str, float]]] = []


def _normal_error(scene, mesh) -> dict[str, float]:
    """``normal_error_mean_deg``, ``normal_error_max_deg``: the angle between the mesh's
    vertex normals and the exact surface's normal at the vertices (NaN for a mesh file, or
    per-corner normals); kept for the latest mesh object and mesh table."""
    if _NORMAL_ERRORS and _NORMAL_ERRORS[0][0] is mesh and _NORMAL_ERRORS[0][1] == scene.mesh:
        return dict(_NORMAL_ERRORS[0][2])
    values = _normal_error_of(scene, mesh)
    _NORMAL_ERRORS[:] = [(mesh, scene.mesh, values)]
    return dict(values)


def _normal_error_of(scene, mesh) -> dict[str, float]:
    """``_normal_error``, computed."""
    from ..shapes import Sphere

    spec = scene.mesh
    nan = {"normal_error_mean_deg": math.nan, "normal_error_max_deg": math.nan}
    if scene.objects or mesh.normals is None or mesh.normal_faces is not None:
        return nan  # (a scene of objects: no one surface)
    if spec.sphere is not None:
        record = Sphere(radius=float(spec.sphere.radius))
    elif spec.surface is not None:
        record = spec.surface.record()
    else:
        return nan
    exact = record.normals_at(mesh.vertices)
    sin = np.linalg.norm(np.cross(exact, mesh.normals), axis=1)  # exact near 0, as acos is not
    deg = np.degrees(np.arctan2(sin, np.einsum("ij,ij->i", exact, mesh.normals)))
    return {"normal_error_mean_deg": float(deg.mean()), "normal_error_max_deg": float(deg.max())}


def _radius(scene) -> float:
    """The sphere's radius, a surface's bounding radius (scene units); NaN for a mesh file.
    A scene of objects: its first sphere's as placed (NaN when none is a sphere placed by a
    similarity)."""
    if scene.objects:
        from ..renderer.reference import world_surfaces
        from ..shapes import Sphere

        spheres = [r for _, r, *_ in world_surfaces(scene)[0] if isinstance(r, Sphere)]
        return float(spheres[0].radius) if spheres else math.nan
    spec = scene.mesh
    if spec.sphere is not None:
        return float(spec.sphere.radius)
    if spec.surface is not None:
        return float(spec.surface.record().bounding_radius)
    return math.nan


def _row_images(image, bands: np.ndarray) -> dict[str, np.ndarray]:
    """8-bit pixels (``runner.to_8bit``) of the rendered image and of its band map (H, W):
    |K * D| / mean(Y_exact over M) (``metrics.compare_with_band_map``) over
    ``BAND_MAP_FULL_SCALE``."""
    from .runner import to_8bit

    return {"image": to_8bit(image.rgb), "bands": to_8bit(bands / BAND_MAP_FULL_SCALE)}


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}_"))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _scalar(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    if isinstance(v, np.ndarray) and v.size == 1:
        return _scalar(v.item())
    if isinstance(v, (list, tuple, np.ndarray)):
        return json.dumps(np.asarray(v).tolist())
    return v
