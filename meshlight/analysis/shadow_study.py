"""The shadow study: shadow maps against ray-traced shadows (the truth), on the resumable
study runner (``runner.py``: ``--resume``, ``--jobs``, ``--dask``).

It sweeps the map size, the constant and slope-scaled bias (glPolygonOffset units and
factor), percentage-closer filtering, the light's type and its angle of incidence, and
measures each row with ``shadow_rows.measure`` (acne, leaking, shadow edge error, time);
``shadow_report.py`` charts speed against accuracy, names the failure modes with their
numbers and recommends the cheapest map that meets the thresholds. A row's id is its place
(``007-shadow``): the folder's study.json holds the list, so ``--resume`` knows them.

The default sweep (``ShadowSpec.quick``, about 30 rows, well under a minute on a quiet
core) varies one parameter at a time around a base map (``BASE``) plus the combinations
that show the failure modes; ``ShadowSpec.full`` is the whole grid of ``full_tasks``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from ..errors import MeshlightError
from .runner import Presented, StudyType
from .shadow_rows import BASE, LIGHT_TYPES, TASK_KEYS
from .task_lists import TaskList

ROW_FN = "meshlight.analysis.shadow_rows:measure"


def quick_tasks() -> list[dict[str, Any]]:
    """One parameter at a time around ``BASE``, and the failure modes: no bias; a constant
    bias alone at 20, 45 and 80 degrees (acne at grazing light); large biases
    (peter-panning)."""
    changes: list[dict[str, Any]] = [{}]
    changes += [{"size": s} for s in (64, 128, 256, 1024, 2048)]
    changes += [{"slope_bias": s} for s in (0.5, 4.0)]
    changes += [{"pcf": p} for p in (2, 3, 5)]
    changes += [{"light": kind} for kind in LIGHT_TYPES if kind != BASE["light"]]
    changes += [{"angle": a} for a in (20.0, 70.0, 80.0)]
    changes += [{"bias": 0.0, "slope_bias": 0.0}, {"slope_bias": 0.0}]
    for angle in (20.0, 45.0, 80.0):  # a constant bias alone, as the light grazes
        changes += [{"bias": b, "slope_bias": 0.0, "angle": angle} for b in (3e4, 1e5, 3e5)]
    changes += [{"bias": b} for b in (1e6, 4e6, 8e6)]
    return [{**BASE, **c} for c in changes]


def full_tasks() -> list[dict[str, Any]]:
    """The grid: sizes x (bias, slope bias) pairs x pcf x light types x angles."""
    sizes = (128, 256, 512, 1024, 2048)
    biases = ((0.0, 0.0), (4.0, 0.0), (1e4, 0.0), (4.0, 1.5), (4.0, 4.0), (4e6, 1.5))
    grid = itertools.product(sizes, biases, (1, 3), LIGHT_TYPES, (20.0, 45.0, 80.0))
    return [
        {"size": s, "bias": b, "slope_bias": sb, "pcf": p, "light": kind, "angle": a}
        for s, (b, sb), p, kind, a in grid
    ]


def _check_task(i: int, t: Any, source: str) -> dict[str, Any]:
    from ..scene import ShadowMapSpec

    if not isinstance(t, dict) or set(t) != set(TASK_KEYS):
        raise MeshlightError(f"{source}: task {i} must be a table of {', '.join(TASK_KEYS)}")
    if t["light"] not in LIGHT_TYPES:
        raise MeshlightError(
            f"{source}: task {i}: light must be one of {', '.join(LIGHT_TYPES)}, got {t['light']!r}"
        )
    angle = t["angle"]
    if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not 0 <= angle < 90:
        raise MeshlightError(f"{source}: task {i}: angle must lie in [0, 90), got {angle!r}")
    ShadowMapSpec(size=t["size"], bias=t["bias"], slope_bias=t["slope_bias"], pcf=t["pcf"])
    return dict(t)


@dataclass(frozen=True)
class ShadowSpec(TaskList):
    """The study: its row parameters in order (``tasks``), each row's time limit in seconds
    (``timeout_s``), and its ``name``; ``source`` names it in messages."""

    tasks: tuple[dict[str, Any], ...]
    timeout_s: float = 120.0
    name: str = "shadows"
    source: str = "the shadow study"
    row_fn: ClassVar[str] = ROW_FN

    def __post_init__(self):
        self.check_timeout()
        tasks = tuple(_check_task(i, t, self.source) for i, t in enumerate(self.tasks))
        object.__setattr__(self, "tasks", tasks)

    @classmethod
    def quick(cls, timeout_s: float = 120.0) -> ShadowSpec:
        """The default sweep (``quick_tasks()``)."""
        return cls(tuple(quick_tasks()), timeout_s)

    @classmethod
    def full(cls, timeout_s: float = 120.0) -> ShadowSpec:
        """The whole grid (``full_tasks()``)."""
        return cls(tuple(full_tasks()), timeout_s, name="shadows (full grid)")

    def row_id(self, i: int, task: dict[str, Any]) -> str:
        return f"{i:03d}-shadow"


def _present(out: Path, spec: ShadowSpec, rows, missing, summary) -> Presented:
    from .shadow_report import make_charts, write_report

    charts = make_charts(rows, out / "charts")
    return Presented(charts, write_report(out, spec, rows, missing, charts))


SHADOWS = StudyType(
    name="shadows", read=ShadowSpec.from_stored, present=_present, columns=TASK_KEYS
)


shadow_study = SHADOWS.run  # (spec: ShadowSpec.quick() or .full(); None with resume)
rebuild = SHADOWS.rebuild
