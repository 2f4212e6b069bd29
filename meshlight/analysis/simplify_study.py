"""The simplification and silhouette study: methods x targets, uniform against adaptive, on
the resumable study runner (``runner.py``: ``--resume``, ``--jobs``, ``--dask``).

Its rows are listed explicitly (``SimplifySpec.tasks``: the row parameters, each with its
``kind``; ``study_tasks`` and ``quick_tasks`` make the full and the quick lists) and measured
by ``simplify_rows.measure`` (the row kinds are described there); ``simplify_report.py``
draws the charts (time against Hausdorff and against image error with the Pareto fronts;
silhouette error against triangle count; refined meshes beside their renders) and writes
the report. A row's id is its place and kind (``003-uniform_sphere``): the folder's
study.json holds the list, so ``--resume`` knows them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from ..errors import MeshlightError
from ..vocabulary import SIMPLIFY_METHODS as METHODS
from .runner import Presented, StudyType
from .simplify_rows import (
    ADAPTIVE_BASE_LEVEL,
    BOUNDS_PX,
    FINE_SPHERE,
    RATIOS,
    REFINE_RATIO,
    REFINE_SCAN,
    ROW_KINDS,
    SCANS,
    SPHERE_LEVELS,
)
from .task_lists import TaskList

ROW_FN = "meshlight.analysis.simplify_rows:measure"
#: the row parameters a task may give (with ``kind``, one of simplify_rows.ROW_KINDS)
TASK_KEYS = ("kind", "mesh", "method", "ratio", "level", "max_error_px")


def study_tasks(
    scans=SCANS,
    methods=METHODS,
    ratios=RATIOS,
    bounds_px=BOUNDS_PX,
    fine_sphere=FINE_SPHERE,
    sphere_levels=SPHERE_LEVELS,
) -> list[dict[str, Any]]:
    """The rows of the study, as row parameters (dicts with their ``kind``): every mesh of
    ``scans`` and ``fine_sphere`` x method x face ratio; the uniform ``sphere_levels`` and the
    adaptive sphere at every bound (px); the refinement scan simplified to each ratio and, at
    5 %, refined to each bound, per method."""
    tasks = []
    for source in (*scans, fine_sphere):
        for method in methods:
            for ratio in ratios:
                tasks.append({"kind": "simplify", "mesh": source, "method": method, "ratio": ratio})
    for level in sphere_levels:
        tasks.append({"kind": "uniform_sphere", "level": level})
    for b in bounds_px:
        tasks.append({"kind": "adaptive_sphere", "level": ADAPTIVE_BASE_LEVEL, "max_error_px": b})
    for method in methods:
        for ratio in ratios:
            tasks.append(
                {"kind": "scan_silhouette", "mesh": REFINE_SCAN, "method": method, "ratio": ratio}
            )
        for b in bounds_px:
            tasks.append(
                {
                    "kind": "scan_silhouette",
                    "mesh": REFINE_SCAN,
                    "method": method,
                    "ratio": REFINE_RATIO,
                    "max_error_px": b,
                }
            )
    return tasks


def quick_tasks() -> list[dict[str, Any]]:
    """A small version of the study (about 30 rows, a minute or two on one core): the bone
    scan and an icosahedron level 4, two ratios, uniform levels 3 and 4, bounds 1 and 0.5 px."""
    return study_tasks(
        scans=("bone.ply",),
        ratios=(REFINE_RATIO, 0.25),
        bounds_px=(1.0, 0.5),
        fine_sphere="sphere:icosahedron:4",
        sphere_levels=(3, 4),
    )


@dataclass(frozen=True)
class SimplifySpec(TaskList):
    """The study: its row parameters in order (``tasks``), each row's time limit in seconds
    (``timeout_s``), and its ``name``; ``source`` names it in messages."""

    tasks: tuple[dict[str, Any], ...]
    timeout_s: float = 300.0
    name: str = "simplification"
    source: str = "the simplification study"
    row_fn: ClassVar[str] = ROW_FN

    def __post_init__(self):
        self.check_timeout()
        for i, t in enumerate(self.tasks):
            unknown = sorted(set(t) - set(TASK_KEYS)) if isinstance(t, dict) else None
            if unknown is None or t.get("kind") not in ROW_KINDS or unknown:
                raise MeshlightError(
                    f"{self.source}: task {i} ({t!r}) must be a table of {', '.join(TASK_KEYS)}"
                    f" with kind one of {', '.join(ROW_KINDS)}"
                )
        object.__setattr__(self, "tasks", tuple(dict(t) for t in self.tasks))

    @classmethod
    def full(cls, timeout_s: float = 300.0) -> SimplifySpec:
        """The whole study (``study_tasks()``)."""
        return cls(tuple(study_tasks()), timeout_s)

    @classmethod
    def quick(cls, timeout_s: float = 300.0) -> SimplifySpec:
        """The small study (``quick_tasks()``)."""
        return cls(tuple(quick_tasks()), timeout_s, name="simplification (quick)")

    def row_id(self, i: int, task: dict[str, Any]) -> str:
        return f"{i:03d}-{task['kind']}"


def _present(out: Path, spec: SimplifySpec, rows, missing, summary) -> Presented:
    from .simplify_report import make_charts, write_report

    charts = make_charts(rows, out / "charts")
    return Presented(charts, write_report(out, spec, rows, missing, charts))


SIMPLIFICATION = StudyType(
    name="simplification",
    read=SimplifySpec.from_stored,
    present=_present,
    columns=TASK_KEYS,
)


simplify_study = SIMPLIFICATION.run  # (spec: SimplifySpec.full() or .quick(); None with resume)
rebuild = SIMPLIFICATION.rebuild
