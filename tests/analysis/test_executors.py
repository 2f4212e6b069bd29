"""The local process executor: results, errors, dead workers, time limits, clean shutdown.

Row functions here are standard-library functions named by dotted path (importable by any
worker): math:sqrt returns, math:sqrt(-1) raises, os:_exit kills its worker, time:sleep hangs.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from meshlight.analysis.executors import LocalExecutor, RowFailure, make_executor, resolve
from meshlight.errors import MeshlightError


def _children() -> set[int]:
    pids: set[int] = set()
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        text = (task / "children").read_text().split()
        pids.update(int(p) for p in text)
    return pids


def test_results_are_the_same_whatever_the_number_of_jobs():
    tasks = [(str(i), float(i * i)) for i in range(7)]
    one = dict(LocalExecutor(1).run("math:sqrt", tasks, timeout_s=30))
    three = dict(LocalExecutor(3).run("math:sqrt", tasks, timeout_s=30))
    assert one == three == {str(i): float(i) for i in range(7)}


def test_each_worker_counts_its_share_of_the_cores(monkeypatch):
    from meshlight.renderer.tuning import CORES_ENV, available_cores

    monkeypatch.delenv(CORES_ENV, raising=False)
    cores = available_cores()
    for jobs in (1, 2):
        ex = LocalExecutor(jobs)
        assert ex.cores == max(1, cores // jobs)
        got = dict(ex.run("os:getenv", [("a", CORES_ENV)], timeout_s=30))
        assert got == {"a": str(ex.cores)}
    monkeypatch.setenv(CORES_ENV, "1")
    assert available_cores() == 1
    monkeypatch.setenv(CORES_ENV, "nonsense")
    assert available_cores() == cores


def test_a_raising_row_a_dying_worker_and_a_hanging_row_are_failures_and_the_rest_finish():
    before = _children()
    ex = LocalExecutor(2)
    sqrt = list(ex.run("math:sqrt", [("a", 4.0), ("b", -1.0), ("c", 9.0)], timeout_s=30))
    got = dict(sqrt)
    assert got["a"] == 2.0 and got["c"] == 3.0
    assert got["b"] == RowFailure("error", "ValueError: math domain error")
    died = dict(ex.run("os:_exit", [("x", 7)], timeout_s=30))
    assert died["x"] == RowFailure("error", "worker process died (exit code 7)")
    hung = dict(ex.run("time:sleep", [("slow", 60.0), ("fast", 0.0)], timeout_s=0.3))
    assert hung["fast"] is None
    assert hung["slow"].status == "timeout" and "0.3 s" in hung["slow"].message
    assert _children() == before  # every worker is gone


def test_closing_the_run_early_stops_the_workers():
    before = _children()
    run = LocalExecutor(2).run("time:sleep", [(str(i), 0.2) for i in range(6)], timeout_s=30)
    key, value = next(run)
    assert value is None
    assert len(_children() - before) == 2
    run.close()
    assert _children() == before


def test_bad_arguments_are_user_errors():
    with pytest.raises(MeshlightError, match="--jobs must be a positive integer"):
        LocalExecutor(0)
    with pytest.raises(MeshlightError, match="cannot be imported"):
        resolve("meshlight.nowhere:f")
    with pytest.raises(MeshlightError, match="tcp://HOST:PORT or local:N"):
        make_executor(dask="127.0.0.1:8786")
    with pytest.raises(MeshlightError, match="positive number of workers"):
        make_executor(dask="local:zero")


def test_a_row_time_limit_does_not_count_the_worker_start_up(tmp_path, monkeypatch):
    # a row function whose module takes 1.5 s to import: the rows still meet a 0.3 s limit
    (tmp_path / "slow_start.py").write_text(
        "import time\ntime.sleep(1.5)\n\ndef double(x):\n    return 2 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))  # the workers see the driver's sys.path
    got = dict(LocalExecutor(2).run("slow_start:double", [("a", 1), ("b", 2)], timeout_s=0.3))
    assert got == {"a": 2, "b": 4}
    got = dict(LocalExecutor(1).run("math:sqrt", [("a", 9.0)], 0.3, preload=["slow_start:double"]))
    assert got == {"a": 3.0}


def test_workers_that_cannot_start_cost_one_row_each_and_the_run_ends():
    before = _children()
    got = dict(LocalExecutor(2).run("no_such_module:f", [("a", 1), ("b", 2), ("c", 3)], 5))
    assert set(got) == {"a", "b", "c"}
    assert all(f.status == "error" and "died while starting" in f.message for f in got.values())
    assert _children() == before


def test_a_worker_takes_its_own_affinity_first_then_a_free_one_then_any():
    from collections import deque

    from meshlight.analysis.executors import _take

    def rows(*groups):
        return deque((f"{g}{i}", {"affinity": g}) for i, g in enumerate(groups))

    pending = rows("a", "a", "b", "b", "c")
    assert _take(pending, None, set())[0] == "a0"  # a new worker: the first row
    assert _take(pending, None, {"a"})[0] == "b2"  # another: a group nobody is on
    assert _take(pending, "a", {"b"})[0] == "a1"  # its own group's next row
    assert _take(pending, "a", {"b"})[0] == "c4"  # its group done: a free one
    assert _take(pending, "c", {"b"})[0] == "b3"  # nothing free: helps with b
    assert not pending
    plain = deque([("x", 1.0), ("y", 2.0)])  # tasks without an affinity: in order
    assert [_take(plain, None, set())[0] for _ in range(2)] == ["x", "y"]


def test_a_workers_warnings_are_one_line_on_stderr_and_its_prints_never_reach_stdout(capfd):
    """A row's warning was printed in Python's default form (the worker's file path, line
    number and source line: three lines); a row that printed wrote into the driver's
    stdout, which is the command's data (``--json``)."""
    ex = LocalExecutor(1)
    got = dict(ex.run("warnings:warn", [("w", "two\nlines")], timeout_s=30))
    assert got == {"w": None}
    assert dict(ex.run("builtins:print", [("p", "chatter")], timeout_s=30)) == {"p": None}
    out, err = capfd.readouterr()
    assert out == ""
    assert err.splitlines() == ["warning: two lines", "chatter"]
