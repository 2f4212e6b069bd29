"""analysis.behind: work queued behind the caller on one thread, and dropped with its row."""

import threading

import pytest

from meshlight.analysis import behind
from meshlight.analysis.runner import RowTimeout, run_task


def test_later_gives_one_value_whoever_computes_it():
    gate = threading.Event()
    blocker = behind.later(gate.wait)  # holds the thread, so the next ones wait their turn
    calls = []
    queued = behind.later(lambda: calls.append(1) or len(calls))
    failing = behind.later(lambda: 1 / 0)
    assert queued() == 1 and queued() == 1  # not begun: computed here, once
    with pytest.raises(ZeroDivisionError):
        failing()
    with pytest.raises(ZeroDivisionError):  # the same error again, not a cancelled future's
        failing()
    gate.set()
    assert blocker() is True and calls == [1]
    ran = behind.later(lambda: threading.current_thread().name)
    behind.pool().submit(lambda: None).result()  # through the queue: ran there
    assert ran().startswith(behind.THREAD_NAME)


def test_drop_queued_cancels_what_the_thread_has_not_begun():
    gate, running = threading.Event(), threading.Event()
    blocker = behind.later(lambda: running.set() or gate.wait())
    ran = []
    queued = [behind.later(lambda i=i: ran.append(i) or i) for i in range(3)]
    running.wait(5)
    assert behind.drop_queued() == 3  # the running one finishes
    gate.set()
    assert blocker() is True
    behind.pool().submit(lambda: None).result()
    assert ran == []  # none ran on the thread
    assert [q() for q in queued] == [0, 1, 2]  # asked for anyway: computed by the caller
    assert behind.drop_queued() == 0


GATE = threading.Event()
RAN: list[str] = []


def failing_row(task, deadline):
    """A row that queues its metrics behind it, then passes its time limit."""
    behind.later(GATE.wait)
    behind.later(lambda: RAN.append("metrics"))
    raise RowTimeout("passed its time limit of 0.1 s")


def test_a_failed_row_leaves_nothing_queued_for_the_next_row():
    GATE.clear()
    RAN.clear()
    task = {"row_fn": f"{__name__}:failing_row", "timeout_s": 0.1, "id": "r", "index": 0}
    record = run_task(task | {"params": {}})
    assert record.status == "timeout"
    GATE.set()
    behind.pool().submit(lambda: None).result()
    assert RAN == []


_ROWS_IMPORTING = r"""
import sys, threading
from meshlight.analysis import sbc
sbc.FILTER_THREADS = 2  # rows queue their metrics behind them, as a worker with 2 cores
from meshlight.analysis.runner import run_task
from meshlight.analysis.study_spec import StudySpec
from meshlight.scene.toml import read_toml

behind_imports = []
class Spy:  # asked for every module not yet imported
    def find_spec(self, name, path=None, target=None):
        if threading.current_thread() is not threading.main_thread():
            behind_imports.append(name)
sys.meta_path.insert(0, Spy())
data = read_toml(sys.argv[1], "study file")
data["scene"]["image"] = {"width": 48, "height": 48}
data["axes"].update(level=[1], size=[48])
spec = StudySpec.from_dict(data, base_dir=sys.argv[1].rsplit("/", 1)[0], source=sys.argv[1])
rows = spec.rows()
picked = {}
for t in rows:  # one row of each base, shading and outline
    picked.setdefault((t.params["base"], t.params["shading"], t.params["refine_silhouette"]), t)
for t in picked.values():
    record = run_task(t.to_dict())
    assert record.status == "ok", record.error
print(len(picked), sorted(set(behind_imports)))
"""


def test_work_behind_a_row_imports_nothing_itself():
    """Every module the metrics queued behind a row import is imported by the row's own
    thread first (``measure._import_for_behind``): two threads importing at once can
    deadlock on the import locks (importlib's _DeadlockError failed a row once)."""
    import subprocess
    import sys
    from pathlib import Path

    toml = Path(__file__).resolve().parents[2] / "data" / "studies" / "default.toml"
    out = subprocess.run(
        [sys.executable, "-c", _ROWS_IMPORTING, str(toml)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    n, imported = out.stdout.strip().split(" ", 1)
    assert int(n) >= 12 and imported == "[]"
