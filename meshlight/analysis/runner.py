"""The resumable study runner: run a study's rows on an executor, keep every finished row on
disk as it completes, and rebuild the tables and the study's own charts and report.

Every study (the tessellation study of ``study.py``, the simplification, shadow and mesh
studies) runs here (``StudyType.run``); what differs is a ``StudyType``: how its spec is read
back from the folder, and how its rows are presented. The study folder (everything is
rebuilt from ``study.json`` + ``rows/``)::

    study.json         the resolved spec and the study type (so ``--resume DIR`` knows the rows)
    rows/<id>.json     one finished row each (rows.RowRecord), written atomically
    images/<id>.png    a row's images (<id>-<name>.png for the others), when it keeps any
    results.csv        all rows, one line each (rebuilt from rows/)
    results.json       the same, with the spec, the failures and the study's summary
    charts/*.png, report.md    the study's presentation (a tessellation study adds report.html)

A spec is any object with ``name``, ``source``, ``timeout_s``, ``to_dict()`` and ``rows()``:
row tasks with ``id``, ``index``, ``params`` and ``to_dict()``, a plain dict holding
``row_fn`` (the ``package.module:function`` that measures the row, ``fn(task, deadline) ->
values``) and ``timeout_s``. ``run_task`` (in the worker) calls it and makes the row record.
A row's images come back as 8-bit pixels (``to_8bit``) and the driver encodes them as PNG
(``png_bytes``) while the worker measures the next row: the encoding (about 4 ms an image)
was a tenth of a study row's time in the worker.
A row is recomputed by ``resume`` only when it has no successful record (missing, or
recorded as failed); a row that raises or passes its time limit is recorded with its error
and the study goes on.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import socket
import threading
import time
import traceback
import warnings
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MeshlightError, MeshlightWarning
from ..files import atomic_write_bytes, make_folder
from . import behind
from .executors import RowFailure, make_executor, resolve
from .rows import RowRecord

TASK_FN = "meshlight.analysis.runner:run_task"
#: what ``clear`` removes from a study folder (only what the runner and presentations write)
FOLDERS = ("rows", "images", "charts")
"""A study folder's subfolders."""
FILES = ("results.csv", "results.json", "report.md", "report.html", "study.json")
"""A study folder's files."""


# ---- in the worker ------------------------------------------------------------------------------
class RowTimeout(Exception):
    """Raised by Deadline.check when a row passes its time limit."""


class Deadline:
    """The time limit of one row: ``check()`` between stages raises RowTimeout."""

    def __init__(self, seconds: float):
        self.seconds = seconds
        self.end = time.monotonic() + seconds

    def check(self) -> None:
        if time.monotonic() > self.end:
            raise RowTimeout(f"passed its time limit of {self.seconds:g} s")


def run_task(task: dict[str, Any]) -> RowRecord:
    """Measure one row (runs in a worker): ``task["row_fn"]`` under the row's deadline.
    Never raises for the row's own errors: they come back as status "error" / "timeout"
    with the message (a bug's message says where it was raised)."""
    t0 = time.perf_counter()
    values: dict[str, Any] = {}
    status, error = "ok", ""
    try:
        values = resolve(task["row_fn"])(task, Deadline(task["timeout_s"]))
    except RowTimeout as exc:
        status, error = "timeout", str(exc)
    except MeshlightError as exc:
        status, error = "error", str(exc)
    except Exception as exc:
        status = "error"
        where = traceback.extract_tb(exc.__traceback__)[-1]
        error = f"{type(exc).__name__}: {exc} (at {Path(where.filename).name}:{where.lineno})"
    if status != "ok":  # its metrics queued behind it would run into the next row's time
        behind.drop_queued()
    images = values.pop("_images", {}) if status == "ok" else {}
    return RowRecord(
        id=task["id"],
        index=task["index"],
        params=task["params"],
        status=status,
        error=error,
        values=values if status == "ok" else {},
        wall_s=time.perf_counter() - t0,
        host=socket.gethostname(),
        pid=os.getpid(),
        images=images,
    )


# ---- the study types ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Presented:
    """What a study's presentation wrote: its charts (name -> PNG) and its report."""

    charts: dict[str, Path]
    report: Path


@dataclass(frozen=True)
class StudyType:
    """A kind of study the runner runs.

    ``name``: stored in study.json (a folder without one holds a "tessellation" study).
    ``read(data, source)``: the spec from its ``to_dict()``. ``columns``: the parameters that
    lead results.csv. ``summarise(spec, rows) -> dict``: entries added to results.json.
    ``present(out, spec, rows, missing, summary) -> Presented``: the charts and the report.
    ``rows`` are table rows (RowRecord.flat) in spec order; ``missing`` the ids not computed.
    ``warm()``: imports what ``present`` will (matplotlib, the report's modules), run in a
    thread of the driver while the rows run (``warm_up``). ``load(path)``: the spec from a
    file (a study file, a mesh) where ``run`` is given a path instead of a spec.
    """

    name: str
    read: Callable[[dict[str, Any], str], Any]
    present: Callable[..., Presented]
    columns: tuple[str, ...] = ()
    summarise: Callable[[Any, list[dict[str, Any]]], dict[str, Any]] | None = None
    warm: Callable[[], None] | None = None
    load: Callable[[str | os.PathLike], Any] | None = None

    def run(
        self,
        spec,
        out_dir: str | os.PathLike,
        jobs: int = 1,
        dask: str | None = None,
        resume: bool = False,
        progress: Callable[[int, int], None] | None = None,
        executor=None,
    ) -> StudyResult:
        """Run a study of this type into ``out_dir`` and rebuild its tables and presentation.

        ``spec``: the study's spec (or a path, where ``load`` makes the spec of it); with
        ``resume=True`` it may be None (the folder's own study.json is used), otherwise it
        must match the folder's. ``jobs``: local worker processes; ``dask``:
        "tcp://HOST:PORT" or "local:N" instead. ``progress(done, total)`` counts finished
        rows (already finished ones included). ``executor``: an object with ``run(fn_name,
        [(key, task)], timeout_s, preload)`` and ``close()`` to use instead.
        KeyboardInterrupt stops the workers and propagates; the folder stays resumable.
        """
        out = Path(out_dir)
        if isinstance(spec, (str, os.PathLike)) and self.load is not None:
            spec = self.load(spec)
        spec = _open_folder(self, spec, out, resume)
        tasks = spec.rows()
        by_id = {t.id: t for t in tasks}
        records = adopt_rows(out, tasks, load_rows(out)) if resume else load_rows(out)
        finished = {r.id for r in records if r.ok and r.id in by_id}
        todo = [t for t in tasks if t.id not in finished]
        done, total = len(tasks) - len(todo), len(tasks)
        # the workers (or the Dask scheduler) first: a bad address or a failed start leaves
        # no study.json behind
        ex = (executor or make_executor(jobs, dask)) if todo else None
        warm = None
        try:
            if not resume:
                _start_folder(self, spec, out)
            if progress:
                progress(done, total)
            if todo:
                warm = warm_up(self)
                work = [(t.id, t.to_dict()) for t in todo]
                row_fns = sorted({task["row_fn"] for _, task in work})  # imported before the rows
                with closing(ex.run(TASK_FN, work, spec.timeout_s, preload=row_fns)) as results:
                    for key, outcome in results:
                        if isinstance(outcome, RowFailure):
                            t = by_id[key]
                            outcome = RowRecord.failed(
                                t.id, t.index, t.params, outcome.status, outcome.message
                            )
                        write_row(out, outcome)
                        done += 1
                        if progress:
                            progress(done, total)
        finally:
            if ex is not None and executor is None:
                ex.close()
        if warm is not None:
            warm.join()  # (the presentation may fork: no thread of ours left running)
        return self.rebuild(out)

    def rebuild(self, out_dir: str | os.PathLike) -> StudyResult:
        """Rebuild results.csv, results.json, the charts and the report from the row files."""
        out = Path(out_dir)
        spec = read_spec(self, out)
        order = {t.id: t.index for t in spec.rows()}
        rows = sorted((r for r in load_rows(out) if r.id in order), key=lambda r: order[r.id])
        have = {r.id for r in rows}
        missing = [i for i in order if i not in have]
        flat = [r.flat() for r in rows]
        csv_path, json_path = out / "results.csv", out / "results.json"
        atomic_write_bytes(csv_path, to_csv(flat, self.columns).encode())
        summary = self.summarise(spec, flat) if self.summarise else {}
        table = {
            "spec": spec.to_dict(),
            "rows": flat,
            "failures": [f for f in flat if f["status"] != "ok"],
            "missing": missing,
            **summary,
        }
        atomic_write_bytes(json_path, dumps(table).encode())
        shown = self.present(out, spec, flat, missing, summary)
        return StudyResult(
            out, spec, rows, missing, csv_path, json_path, shown.report, shown.charts
        )


@dataclass(frozen=True)
class StudyResult:
    """What a study left in ``out_dir``: the ``rows`` (records in spec order), the ids still
    ``missing`` (an interrupted study), and the paths of the tables, charts and report."""

    out_dir: Path
    spec: Any
    rows: list[RowRecord]
    missing: list[str]
    csv_path: Path
    json_path: Path
    report_path: Path
    charts: dict[str, Path]

    @property
    def failures(self) -> list[RowRecord]:
        return [r for r in self.rows if not r.ok]


# ---- running ------------------------------------------------------------------------------------
def warm_up(kind: StudyType) -> threading.Thread | None:
    """Start ``kind.warm`` in a daemon thread (None when it has none): the driver only waits
    for its workers while the rows run, and the presentation's imports (matplotlib alone
    about a second) were otherwise part of the wait from the last row to the report."""
    if kind.warm is None:
        return None
    # the rows' PNGs (``png_bytes``) import Pillow in this thread meanwhile, as matplotlib
    # does in that one: imported here first, so no two threads import it at once (the
    # import locks of two threads importing at once can deadlock)
    from PIL import Image  # noqa: F401

    thread = threading.Thread(
        target=_quietly, args=(kind.warm,), name="meshlight-warm", daemon=True
    )
    thread.start()
    return thread


def _quietly(fn: Callable[[], None]) -> None:
    try:
        fn()
    except Exception:  # (a missing extra, say: the presentation reports its own errors)
        pass


def _open_folder(kind: StudyType, spec, out: Path, resume: bool):
    stored_path = out / "study.json"
    if resume:
        stored = read_spec(kind, out)
        if spec is not None and spec.to_dict() != stored.to_dict():
            raise MeshlightError(
                f"--resume {out}: the folder holds a different study than {spec.source}; "
                "resume without a study file, or use a new --out folder"
            )
        return stored
    if spec is None:
        raise MeshlightError("give a study file (or flags) to start a study")
    if stored_path.exists():
        raise MeshlightError(
            f"{out} already holds a study; continue it with --resume {out}, or choose another "
            "--out folder"
        )
    return spec


def _start_folder(kind: StudyType, spec, out: Path) -> None:
    """A new study's folder: rows/ and study.json (the record ``--resume`` reads)."""
    make_folder(out / "rows")
    stored = {"study": kind.name, **spec.to_dict()}
    atomic_write_bytes(out / "study.json", json.dumps(stored, indent=2).encode())


def read_spec(kind: StudyType, out: Path):
    """The spec stored in the study folder ``out`` (which must hold a study of ``kind``)."""
    path = out / "study.json"
    if not path.exists():
        raise MeshlightError(
            f"--resume {out}: no study.json there; it is not a study folder (start the "
            "study with --out instead)"
        )
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MeshlightError(f"{path}: not a meshlight study record ({exc})") from None
    if not isinstance(data, dict):
        raise MeshlightError(f"{path}: not a meshlight study record")
    held = data.pop("study", "tessellation")
    if held != kind.name:
        raise MeshlightError(f"{out} holds a {held} study, not a {kind.name} study")
    return kind.read(data, str(path))


def clear(out_dir: str | Path) -> None:
    """Remove a study's files from ``out_dir`` (only what a study writes; the folder must
    hold a study.json)."""
    import shutil

    out = Path(out_dir)
    if not (out / "study.json").exists():
        raise MeshlightError(f"{out} is not a study folder (no study.json); not clearing it")
    for sub in FOLDERS:
        shutil.rmtree(out / sub, ignore_errors=True)
    for name in FILES:
        (out / name).unlink(missing_ok=True)


# ---- the row files --------------------------------------------------------------------------
def to_8bit(values: np.ndarray) -> np.ndarray:
    """uint8 pixels (the shape of ``values``) of values in [0, 1] (clamped), rounded half to
    even: round(clip(v, 0, 1) * 255). Not ``renderer.image.to_uint8`` (half up, as a
    rendered PNG): the study's row images have always rounded so, and keep their bytes."""
    pixels = np.clip(values, 0.0, 1.0)
    pixels *= 255.0
    return np.rint(pixels, out=pixels).astype(np.uint8)


#: the latest PNGs made, by their pixels (shape, dtype and bytes; not ``measure.digest``,
#: whose module imports this one): the rows that render an image another row rendered
#: (about half the default study's) send the same pixels again
_PNGS: dict[bytes, bytes] = {}
_KEEP_PNGS = 64


def png_bytes(pixels: np.ndarray) -> bytes:
    """PNG of uint8 pixels (H, W) grey or (H, W, 3) RGB (Pillow's defaults); the latest
    ``_KEEP_PNGS`` are kept and given again for equal pixels."""
    key = f"{pixels.dtype.str}{pixels.shape}".encode() + pixels.tobytes()
    png = _PNGS.pop(key, None)
    if png is None:
        from PIL import Image as PILImage

        buf = io.BytesIO()
        PILImage.fromarray(pixels).save(buf, format="PNG")
        png = buf.getvalue()
        if len(_PNGS) >= _KEEP_PNGS:
            del _PNGS[next(iter(_PNGS))]
    _PNGS[key] = png  # (the latest used last)
    return png


def write_row(out: Path, record: RowRecord) -> None:
    """Write one row record (and its images, as PNG) atomically into the study folder."""
    if record.images:
        make_folder(out / "images")
        for name, pixels in record.images.items():
            suffix = "" if name == "image" else f"-{name}"
            atomic_write_bytes(out / "images" / f"{record.id}{suffix}.png", png_bytes(pixels))
    make_folder(out / "rows")
    atomic_write_bytes(out / "rows" / f"{record.id}.json", dumps(record.to_dict()).encode())


def adopt_rows(out: Path, tasks, records: list[RowRecord]) -> list[RowRecord]:
    """``records`` (of ``out/rows``), those under an id no task has but with the index and
    parameters of a task that has no record stored again under that task's id, their images
    renamed with them (a warning says how many): the same row, recorded by a version of
    meshlight that made its id otherwise (a tessellation study's ids hash the row's scene,
    whose keys grew). Parameters compare without the None ones (a column added later)."""
    known = {r.id for r in records}
    ids = {t.id for t in tasks}
    free = {(t.index, _params_key(t.params)): t for t in tasks if t.id not in known}
    kept, adopted = [], 0
    for r in records:
        t = None if r.id in ids else free.pop((r.index, _params_key(r.params)), None)
        if t is None:
            kept.append(r)
            continue
        images = out / "images"
        for old in [images / f"{r.id}.png", *images.glob(f"{r.id}-*.png")]:
            if old.exists():
                os.replace(old, images / (t.id + old.name[len(r.id) :]))
        renamed = dataclasses.replace(r, id=t.id)
        write_row(out, renamed)  # (then the old record goes)
        (out / "rows" / f"{r.id}.json").unlink(missing_ok=True)
        kept.append(renamed)
        adopted += 1
    if adopted:
        warnings.warn(
            f"{out}: {adopted} recorded rows had ids of another meshlight version; taken "
            "for the rows of the same place and parameters (not computed again)",
            MeshlightWarning,
            stacklevel=2,
        )
    return kept


def _params_key(params: dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in params.items() if v is not None}, sort_keys=True)


def load_rows(out: Path) -> list[RowRecord]:
    """Every row record in ``out/rows`` (unreadable files are errors naming the file)."""
    rows = []
    for path in sorted((Path(out) / "rows").glob("*.json")):
        try:
            rows.append(RowRecord.from_dict(json.loads(path.read_text())))
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
            raise MeshlightError(
                f"{path}: not a row record ({exc}); delete it to recompute"
            ) from None
    return rows


# ---- the tables and the presentation ------------------------------------------------------------
def to_csv(flat: list[dict[str, Any]], columns: tuple[str, ...] = ()) -> str:
    """CSV text of table rows; columns in first-seen order (id, index, status, error and
    ``columns`` first)."""
    names: list[str] = ["id", "index", "status", "error", *columns]
    for row in flat:
        names += [k for k in row if k not in names]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for row in flat:
        writer.writerow({k: _csv_value(row.get(k)) for k in names})
    return buf.getvalue()


def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return v


def _json_safe(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_json_safe(x) for x in v]
    return v


def dumps(obj: Any) -> str:
    """JSON text (non-finite numbers as null, as the row files store unmeasured values)."""
    return json.dumps(_json_safe(obj), indent=1, allow_nan=False)
