"""A study of a user's own mesh: how far can it be simplified (and its silhouette refined
onto the original) before this view at this size changes visibly? On the resumable study
runner (``runner.py``: ``--resume``, ``--jobs``, ``--dask``).

The rows: the original mesh, then every installed simplification backend x face ratio x
silhouette refinement bound ("none": simplified only; a bound in px: refined onto the
original mesh, ``geometry.silhouette.refine_silhouette`` with the original as the surface),
each rendered in the scene (its camera, lights, material, shading and image size; the mesh
is ``mesh.path`` with ``mesh.simplify`` and ``mesh.refine_silhouette`` set, so the row is
exactly what ``meshlight shade`` renders for that scene). The reference is the original
mesh rendered with Phong shading and ``reference_samples`` x ``reference_samples``
supersampling. The metrics (``rows.METRICS`` names, so the thresholds and ``recommend.meets``
apply): the shading error over the pixels covered in both images (1/255), the spurious band
contrast there, and the silhouette error as the coverage difference over the reference's
outline length (px). The recommendation is the row with the fewest faces meeting every
threshold (``mesh_report.py`` writes it with the report, the charts, and the images beside
their error maps). A row's id is its place and what it does (``003-fast-0.1-none``).
"""

from __future__ import annotations

import json
import math
import os
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MeshlightError
from ..vocabulary import SIMPLIFY_METHODS
from . import runner
from .rows import DEFAULT_THRESHOLDS, METRICS, STAGES
from .runner import Presented, StudyType

ROW_FN = "meshlight.analysis.mesh_study:mesh_row"
RATIOS = (0.5, 0.2, 0.1, 0.05, 0.02)
BOUNDS_PX = ("none", 0.5)
REFERENCE_SAMPLES = 4
#: a pixel of an error map is white at this error (1/255)
ERROR_MAP_FULL_SCALE = 16.0
#: the row parameters, in table order
PARAM_KEYS = ("method", "ratio", "refine_silhouette")


def installed_methods() -> tuple[str, ...]:
    """The simplification backends whose package is installed here."""
    from ..geometry.simplify import BACKENDS

    return tuple(m for m in SIMPLIFY_METHODS if BACKENDS[m].installed())


@dataclass(frozen=True)
class MeshTask:
    """One row: ``id``, ``index``, ``params`` (method, ratio, refine_silhouette; None for
    the original), the row's ``scene`` and the ``reference`` scene (plain tables)."""

    id: str
    index: int
    params: dict[str, Any]
    scene: dict[str, Any]
    reference: dict[str, Any]
    ppd: float
    repeats: int
    images: bool
    timeout_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "row_fn": ROW_FN,
            "id": self.id,
            "index": self.index,
            "params": self.params,
            "scene": self.scene,
            "reference": self.reference,
            "ppd": self.ppd,
            "repeats": self.repeats,
            "images": self.images,
            "timeout_s": self.timeout_s,
        }


@dataclass(frozen=True)
class MeshStudySpec:
    """The study of the mesh file ``mesh`` (an absolute path) in ``scene`` (a plain scene
    table; its mesh is replaced by the file): ``methods`` x ``ratios`` x ``bounds_px``
    ("none" or a refinement bound in px), timings the median of ``repeats`` renders, the
    reference at ``reference_samples``^2 samples per pixel, ``thresholds`` of
    ``rows.THRESHOLDS``, ``ppd`` for the band contrast. ``source`` names it in messages."""

    mesh: str
    scene: dict[str, Any] = field(default_factory=dict)
    methods: tuple[str, ...] = ()
    ratios: tuple[float, ...] = RATIOS
    bounds_px: tuple[Any, ...] = BOUNDS_PX
    reference_samples: int = REFERENCE_SAMPLES
    thresholds: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_THRESHOLDS))
    ppd: float = 60.0
    repeats: int = 1
    images: bool = True
    timeout_s: float = 300.0
    name: str = "mesh"
    source: str = "the mesh study"

    def __post_init__(self):
        from ..scene import build_table, check_value
        from .study_spec import Thresholds

        fail = self.source
        methods = self.methods or installed_methods()
        unknown = [m for m in methods if m not in SIMPLIFY_METHODS]
        if unknown or not methods:
            raise MeshlightError(
                f"{fail}: methods must be among {', '.join(SIMPLIFY_METHODS)}, got {methods!r}"
            )
        object.__setattr__(self, "methods", tuple(methods))
        for key in ("methods", "ratios", "bounds_px"):  # (each value makes rows of its own)
            values = [repr(v) for v in getattr(self, key)]
            if len(set(values)) != len(values):
                raise MeshlightError(f"{fail}: {key} repeat a value: {list(getattr(self, key))}")
        for r in self.ratios:
            check_value("mesh.simplify.ratio", r, origin=fail, label="ratio")
        for b in self.bounds_px:
            if b != "none":
                check_value("mesh.refine_silhouette.max_error_px", b, origin=fail, label="bound")
        check_value("image.samples", self.reference_samples, origin=fail, label="reference samples")
        object.__setattr__(self, "ratios", tuple(float(r) for r in self.ratios))
        object.__setattr__(self, "bounds_px", tuple(self.bounds_px))
        for key, v in (("repeats", self.repeats), ("timeout", self.timeout_s), ("ppd", self.ppd)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
                raise MeshlightError(f"{fail}: {key} must be a finite number > 0, got {v!r}")
        missing = [k for k in DEFAULT_THRESHOLDS if k not in self.thresholds]
        if missing:
            raise MeshlightError(f"{fail}: thresholds lack {', '.join(missing)}")
        build_table(Thresholds, self.thresholds, origin=fail)  # finite, > 0, no other key

    @classmethod
    def for_mesh(
        cls,
        path: str | os.PathLike,
        scene: dict[str, Any] | None = None,
        fit: bool | None = None,
        base_dir: str | os.PathLike | None = None,
        **options,
    ) -> MeshStudySpec:
        """The study of the mesh file ``path`` (read now: errors name it) in ``scene`` (a
        plain table, default the default scene); ``fit`` (default: when no scene is given)
        aims the camera at the mesh. ``options``: the other fields."""  # fmt: skip
        from ..assembly import fit_camera
        from ..io import load_mesh
        from ..scene import Scene

        p = Path(path).expanduser()
        if not p.is_absolute():
            p = Path(base_dir or Path.cwd()) / p
        p = Path(os.path.normpath(p.absolute()))
        mesh = load_mesh(p)
        table = json.loads(json.dumps(scene or {}))
        if fit or (fit is None and scene is None):
            fitted = fit_camera(Scene.from_dict(table, base_dir=base_dir), mesh).to_dict()
            table["camera"] = fitted["camera"]
        mesh_table = {k: v for k, v in table.get("mesh", {}).items() if k in ("normals",)}
        if mesh_table.get("normals") in ("file", "exact"):
            mesh_table["normals"] = "uniform"  # a simplified mesh has no file normals
        table["mesh"] = {**mesh_table, "path": str(p)}
        Scene.from_dict(table, base_dir=base_dir, source=options.get("source", str(p)))
        return cls(mesh=str(p), scene=table, **options)

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": 1,
            "name": self.name,
            "mesh": self.mesh,
            "scene": self.scene,
            "methods": list(self.methods),
            "ratios": list(self.ratios),
            "bounds_px": list(self.bounds_px),
            "reference_samples": self.reference_samples,
            "thresholds": self.thresholds,
            "ppd": self.ppd,
            "repeats": self.repeats,
            "images": self.images,
            "timeout": self.timeout_s,
        }

    @classmethod
    def from_stored(cls, data: dict[str, Any], source: str) -> MeshStudySpec:
        try:
            return cls(
                mesh=data["mesh"],
                scene=data["scene"],
                methods=tuple(data["methods"]),
                ratios=tuple(data["ratios"]),
                bounds_px=tuple(data["bounds_px"]),
                reference_samples=int(data["reference_samples"]),
                thresholds=dict(data["thresholds"]),
                ppd=float(data["ppd"]),
                repeats=int(data["repeats"]),
                images=bool(data["images"]),
                timeout_s=float(data["timeout"]),
                name=data["name"],
                source=source,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MeshlightError(f"{source}: not a meshlight study record ({exc})") from None

    def reference_scene(self) -> dict[str, Any]:
        """The original mesh, Phong shaded, supersampled."""
        out = json.loads(json.dumps(self.scene))
        out.setdefault("render", {})["shading"] = "phong"
        out.setdefault("image", {})["samples"] = self.reference_samples
        return out

    def rows(self) -> list[MeshTask]:
        """The original, then methods x ratios x bounds."""
        combos: list[dict[str, Any]] = [dict.fromkeys(PARAM_KEYS)]
        for method in self.methods:
            for ratio in self.ratios:
                for b in self.bounds_px:
                    bound = None if b == "none" else float(b)
                    combos.append({"method": method, "ratio": ratio, "refine_silhouette": bound})
        reference = self.reference_scene()
        tasks = []
        for i, p in enumerate(combos):
            scene = json.loads(json.dumps(self.scene))
            if p["method"] is not None:
                scene["mesh"]["simplify"] = {"ratio": p["ratio"], "method": p["method"]}
                if p["refine_silhouette"] is not None:
                    scene["mesh"]["refine_silhouette"] = {"max_error_px": p["refine_silhouette"]}
            name = (
                "original"
                if p["method"] is None
                else f"{p['method']}-{p['ratio']:g}-{p['refine_silhouette'] or 'none'}"
            )
            tasks.append(
                MeshTask(
                    f"{i:03d}-{name}",
                    i,
                    p,
                    scene,
                    reference,
                    self.ppd,
                    self.repeats,
                    self.images,
                    self.timeout_s,
                )  # fmt: skip
            )
        return tasks


# ---- measuring a row (in a worker) --------------------------------------------------------
_REFERENCE: dict[str, Any] = {}


def _reference_image(table: dict[str, Any]):
    """The reference render, once per worker process."""
    from ..assembly import render
    from ..scene import Scene

    key = json.dumps(table, sort_keys=True)
    if key not in _REFERENCE:
        _REFERENCE.clear()
        _REFERENCE[key] = render(Scene.from_dict(table, source="the mesh study's reference"))
    return _REFERENCE[key]


def mesh_row(task: dict[str, Any], deadline) -> dict[str, Any]:
    """One row: the mesh prepared and rendered ``repeats`` times (median stage times), its
    counts, and its metrics against the reference (module docstring); images: the render
    and its error map (and the reference, on the original's row)."""
    from ..assembly import prepare_mesh, render
    from ..scene import Scene
    from .metrics import coverage_difference, covered_in_both, shading_error
    from .metrics import spurious_band_contrast as band_contrast

    scene = Scene.from_dict(task["scene"], source=f"mesh study row {task['id']}")
    times: dict[str, list[float]] = {s: [] for s in STAGES}
    for _ in range(task["repeats"]):
        timings: dict[str, float] = {}
        mesh = prepare_mesh(scene, timings)
        image = render(scene, mesh, timings)
        for s in STAGES:
            times[s].append(float({**image.timings, **timings}.get(s, 0.0)))
        deadline.check()
    reference = _reference_image(task["reference"])
    deadline.check()
    both = covered_in_both(image, reference)
    out: dict[str, Any] = {"n_vertices": mesh.n_vertices, "n_faces": mesh.n_faces}
    for s in STAGES:
        out[f"time_{s}"] = statistics.median(times[s])
    out["time_total"] = sum(out[f"time_{s}"] for s in STAGES)
    if both.any():
        out.update(shading_error(image, reference, both))
        out.update(band_contrast(image, reference, both, task["ppd"]))
    else:
        out.update({METRICS["rms"]: math.nan, METRICS["sbc"]: math.nan})
    sil = coverage_difference(image.mask, reference.mask)
    out[METRICS["silhouette"]] = sil["silhouette_mean_px"]
    out["outline_px"] = sil["outline_length_px"]
    out = {k: float(v) if isinstance(v, np.floating) else v for k, v in out.items()}
    if task["images"]:
        out["_images"] = _images(image, reference, task["params"]["method"] is None)
    return out


def error_map(image, reference) -> np.ndarray:
    """(H, W) in [0, 1]: the largest channel's |I - I_ref| (coverage-weighted colours, so
    the silhouette shows too) over ``ERROR_MAP_FULL_SCALE``/255."""
    diff = np.abs(np.asarray(image.rgb) - np.asarray(reference.rgb)).max(axis=-1) * 255.0
    return np.clip(diff / ERROR_MAP_FULL_SCALE, 0.0, 1.0)


def heat(x: np.ndarray) -> np.ndarray:
    """(H, W) in [0, 1] -> (H, W, 3) black, red, yellow, white."""
    return np.clip(3.0 * x[..., None] - np.array([0.0, 1.0, 2.0]), 0.0, 1.0)


def _images(image, reference, with_reference: bool) -> dict[str, np.ndarray]:
    """8-bit pixels (``runner.to_8bit``) of the image, its error map and the reference."""
    images = {"image": image.rgb, "error": heat(error_map(image, reference))}
    if with_reference:
        images["reference"] = reference.rgb
    return {name: runner.to_8bit(values) for name, values in images.items()}


# ---- the study type -------------------------------------------------------------------------
def _summarise(spec: MeshStudySpec, rows) -> dict[str, Any]:
    from .mesh_report import recommend_mesh

    best = recommend_mesh(rows, spec.thresholds)
    keys = ("id", *PARAM_KEYS, "n_faces")
    return {"recommendation": None if best is None else {k: best.get(k) for k in keys}}


def _present(out: Path, spec: MeshStudySpec, rows, missing, summary) -> Presented:
    from .mesh_report import make_charts, write_report

    charts = make_charts(rows, out / "charts", out / "images", spec.thresholds)
    return Presented(charts, write_report(out, spec, rows, missing, charts))


MESH = StudyType(
    name="mesh",
    read=MeshStudySpec.from_stored,
    present=_present,
    columns=PARAM_KEYS,
    summarise=_summarise,
    load=MeshStudySpec.for_mesh,
)


# ``mesh_study(spec, out_dir, jobs=1, ...)``: ``spec`` a MeshStudySpec or a mesh file
# (studied in the default scene, the camera aimed at it); None with ``resume``. Then
# results.csv / results.json (with the recommendation), the charts and report.md.
mesh_study = MESH.run
rebuild = MESH.rebuild
