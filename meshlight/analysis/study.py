"""Tessellation-quality studies: sweep a base scene over the axes of a study file
(``study_spec.py``, the axes of ``axes.py``), measure every row (``measure.py``) on the
resumable runner (``runner.py``), and write the tables, the charts (``charts.py``), the
recommendation (``recommend.py``) and the report (``report.py``).

The study folder is the runner's (see there): ``study.json``, ``rows/<id>.json``,
``images/<id>.png`` and ``<id>-bands.png`` (the band map |K * D|), ``results.csv``,
``results.json`` (with the recommendations), ``charts/*.png``, ``report.md`` and
``report.html`` (the same report as one self-contained page, ``report_html.py``).
A row is identified by a stable hash of its resolved configuration (study_spec.row_hash).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from .rows import PARAM_KEYS
from .runner import Presented, StudyResult, StudyType
from .study_spec import StudySpec


def _summarise(spec: StudySpec, rows: list[dict[str, Any]]) -> dict[str, Any]:
    from .recommend import recommend

    return {"recommendations": [r.to_dict() for r in recommend(rows, spec.thresholds)]}


def _present(out: Path, spec: StudySpec, rows, missing, summary) -> Presented:
    from .charts import make_charts
    from .recommend import recommend
    from .report import write_report

    charts = make_charts(rows, out / "charts", out / "images")
    report = write_report(out, spec, rows, missing, charts, recommend(rows, spec.thresholds))
    return Presented(charts, report)


def _warm() -> None:
    """Import what ``_present`` uses (``runner.warm_up`` runs this while the rows run)."""
    from ..geometry import sphere  # noqa: F401  (the report's valence table)
    from . import recommend, report, report_html  # noqa: F401
    from .charts import make_charts  # noqa: F401
    from .figures import figure

    figure()  # matplotlib's Figure and the Agg canvas


TESSELLATION = StudyType(
    name="tessellation",
    read=StudySpec.from_stored,
    present=_present,
    columns=PARAM_KEYS,
    summarise=_summarise,
    warm=_warm,
    load=StudySpec.from_toml,
)


def study(
    spec: StudySpec | str | Path | None,
    out_dir: str | Path,
    jobs: int = 1,
    dask: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    executor=None,
) -> StudyResult:
    """Run a study into ``out_dir`` and build its tables, charts and report.

    ``spec``: a StudySpec or a study file path; with ``resume=True`` it may be None (the
    folder's own study.json is used), otherwise it must match the folder's. ``jobs``: local
    worker processes; ``dask``: "tcp://HOST:PORT" or "local:N" instead. ``progress(done,
    total)`` counts finished rows (already finished ones included). ``executor``: an object
    with ``run(fn_name, [(key, task)], timeout_s)`` and ``close()`` to use instead.
    KeyboardInterrupt stops the workers and propagates; the folder stays resumable.
    """
    return TESSELLATION.run(spec, out_dir, jobs, dask, resume, progress, executor)


rebuild = TESSELLATION.rebuild
