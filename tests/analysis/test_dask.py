"""Studies on a real Dask cluster (loopback only): same rows as locally, lost workers, errors."""

from __future__ import annotations

import os
import signal
import sys

import pytest

from meshlight.analysis.rows import comparable
from meshlight.analysis.study import study
from meshlight.analysis.study_spec import StudySpec
from meshlight.errors import MeshlightError

distributed = pytest.importorskip("distributed")

SPEC = {
    "version": 1,
    "name": "dask",
    "kind": "synthetic",
    "repeats": 1,
    "timeout": 60,
    "axes": {
        "base": ["icosahedron", "tetrahedron"],
        "level": [0, 1, 2],
        "shading": ["flat", "phong"],
    },
    "synthetic": {"sleep": 0.15, "fail_level": 1},
}


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as c:
        yield c


def _rows(result):
    return comparable([r.flat() for r in result.rows])


def test_dask_study_gives_the_same_rows_as_the_local_run(tmp_path, cluster):
    spec = StudySpec.from_dict(SPEC, source="dask-test")
    local = study(spec, tmp_path / "local", jobs=2)
    seen = []
    remote = study(
        spec,
        tmp_path / "dask",
        dask=cluster.scheduler_address,
        progress=lambda d, t: seen.append(d),
    )
    assert _rows(remote) == _rows(local)
    assert seen == list(range(13))  # the bar counts finished rows
    # the raising rows are recorded with their message; the others completed
    failed = remote.failures
    assert len(failed) == 4 and all("synthetic failure at level 1" in r.error for r in failed)
    assert sum(r.status == "ok" for r in remote.rows) == 8
    pids = {r.pid for r in remote.rows if r.status == "ok"}
    assert pids <= set(_worker_pids(cluster).values())  # the rows ran on the cluster


def _worker_pids(cluster) -> dict[str, int]:
    with distributed.Client(cluster) as client:
        return client.run(os.getpid)


def test_a_worker_killed_mid_study_loses_no_row(tmp_path, cluster):
    spec = StudySpec.from_dict(
        {**SPEC, "synthetic": {"sleep": 0.3}, "axes": {**SPEC["axes"], "level": [0, 1, 2, 3]}},
        source="dask-kill",
    )
    victim = next(iter(_worker_pids(cluster).values()))
    killed = []

    def progress(done, total):
        if done == 3 and not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    result = study(spec, tmp_path / "out", dask=cluster.scheduler_address, progress=progress)
    assert killed
    # the victim is gone (its nanny started a new worker process) ...
    assert victim not in _worker_pids(cluster).values()
    # ... and it had rows: the ones it finished before dying, or its rows were rescheduled
    assert result.missing == [] and len(result.rows) == 16
    for r in result.rows:  # rescheduled and finished, or recorded as lost: never dropped
        assert r.status == "ok" or "lost on the cluster" in r.error
    assert sum(r.status == "ok" for r in result.rows) >= 14


def test_local_n_starts_and_stops_its_own_cluster(tmp_path):
    spec = StudySpec.from_dict(
        {**SPEC, "synthetic": {"sleep": 0.0, "fail_level": 1}}, source="dask-local"
    )
    result = study(spec, tmp_path / "out", dask="local:2")
    assert len(result.rows) == 12 and len(result.failures) == 4


def test_without_dask_the_flag_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)
    spec = StudySpec.from_dict(SPEC, source="no-dask")
    with pytest.raises(MeshlightError, match=r'pip install "meshlight\[dask\]"'):
        study(spec, tmp_path / "out", dask="local:2")


def test_a_bad_address_leaves_nothing_behind(tmp_path, capsys):
    from meshlight_cli.main import main

    spec = StudySpec.from_dict(SPEC, source="bad-address")
    with pytest.raises(MeshlightError, match="unknown address scheme 'bogus'"):
        study(spec, tmp_path / "lib", dask="bogus://x")
    assert not (tmp_path / "lib").exists()  # the scheduler is reached before study.json
    argv = ["study", "--level", "0", "--shading", "flat", "--size", "16", "--dask", "bogus://x"]
    assert main([*argv, "--out", str(tmp_path / "cli")]) == 1
    assert "error: --dask 'bogus://x'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # the folder the command made is gone too


@pytest.mark.parametrize(
    ("address", "match"),
    [
        ("tcp://127.0.0.1:99999", "Port out of range"),
        ("tcp://127.0.0.1:x", "Port could not be cast"),
        ("tcp://127.0.0.1:0", "port 0"),
    ],
)
def test_a_bad_port_is_refused_at_once(tmp_path, address, match):
    """A port past 65535 (or none a scheduler can have) waited 30 s for a connection, then
    said it could not reach the scheduler; now the port is refused before connecting."""
    spec = StudySpec.from_dict(SPEC, source="bad-port")
    with pytest.raises(MeshlightError, match=match):
        study(spec, tmp_path / "lib", dask=address)
    assert not (tmp_path / "lib").exists()


def test_rows_past_their_time_limit_are_recorded_on_dask_too(tmp_path, cluster):
    # Dask cannot stop a running task: the row checks its own deadline between stages
    spec = StudySpec.from_dict(
        {
            **SPEC,
            "timeout": 0.1,
            "axes": {"base": ["icosahedron"], "level": [0, 2], "shading": ["flat"]},
            "synthetic": {"sleep": 0.3},
        },
        source="dask-timeout",
    )
    result = study(spec, tmp_path / "out", dask=cluster.scheduler_address)
    assert [r.status for r in result.rows] == ["timeout", "timeout"]
    assert all("time limit of 0.1 s" in r.error for r in result.rows)
    assert "## Failures" in result.report_path.read_text()


def test_local_cluster_workers_leave_ctrl_c_to_the_driver():
    """A terminal's Ctrl-C reaches the whole process group: the workers of local:N ignore it
    (the driver stops them cleanly) instead of dying with tracebacks."""
    import time

    from meshlight.analysis.executors import DaskExecutor

    # (the handler before: Python's default, or SIG_IGN in a shell's background job)
    before = signal.getsignal(signal.SIGINT)
    ex = DaskExecutor("local:1")
    try:
        [pid] = ex.client.run(os.getpid).values()
        os.kill(pid, signal.SIGINT)
        time.sleep(1.0)
        assert list(ex.client.run(os.getpid).values()) == [pid]  # the same process, alive
    finally:
        ex.close()
    assert signal.getsignal(signal.SIGINT) is before  # restored


#: run in each Dask worker: the synthetic rows print and warn (a row's chatter)
_CHATTY = """
import meshlight.analysis.measure as measure
def chatty(task, deadline, row=measure.synthetic_row):
    import warnings
    print("row chatter")
    warnings.warn("row warning\\nsecond line")
    return row(task, deadline)
measure.synthetic_row = chatty
"""


def test_a_rows_prints_and_warnings_never_reach_stdout_on_dask(tmp_path, monkeypatch, capfd):
    """``study --dask ... --json``: what a row printed reached the driver's stdout, which is
    the command's data (only the local workers sent it to stderr); now stdout is the JSON
    alone, the chatter on stderr and a warning one line, as from local workers."""
    import json

    from meshlight.analysis import executors
    from meshlight_cli.main import main

    class Chatty(executors.DaskExecutor):
        def __init__(self, address):
            super().__init__(address)
            self.client.run(exec, _CHATTY, {})  # (its own globals: builtins.print)

    monkeypatch.setattr(executors, "DaskExecutor", Chatty)
    study_file = tmp_path / "study.toml"
    study_file.write_text(
        'version = 1\nkind = "synthetic"\n[axes]\nbase = ["icosahedron"]\nlevel = [0, 1]\n'
        'shading = ["flat"]\n'
    )
    argv = ["study", str(study_file), "--dask", "local:1", "--json", "--out", str(tmp_path / "o")]
    assert main(argv) == 0
    out, err = capfd.readouterr()
    assert json.loads(out)["ok"] == 2
    assert err.count("row chatter") == 2
    assert err.count("warning: row warning second line") == 2


_EVENTS: dict = {}


def _overlapping_row(task: str) -> str:
    """Row "a" prints, warns and has another thread (not a row's: the driver's, in an
    in-process cluster) print, then waits for row "b" to be running; "b" outlives "a"."""
    import threading
    import time
    import warnings

    if task == "a":
        print("row a")
        warnings.warn("row a warns", stacklevel=1)
        driver = threading.Thread(target=print, args=("driver line",))
        driver.start()
        driver.join()
        _EVENTS["a"].set()
        assert _EVENTS["b"].wait(30)
    else:
        assert _EVENTS["a"].wait(30)
        print("row b")
        _EVENTS["b"].set()
        time.sleep(0.3)  # row a leaves first
    return task


def test_rows_on_threads_of_an_in_process_worker_keep_the_drivers_stdout(capsys):
    """``redirect_stdout`` per row is process-wide: on a worker of two threads, row a leaving
    before row b left stdout on stderr for good, and while a row ran on a worker in the
    driver's process, the driver's own prints went to stderr. Now only the rows' threads
    write to stderr."""
    import threading

    from meshlight.analysis.executors import DaskExecutor

    _EVENTS.update(a=threading.Event(), b=threading.Event())
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0"
    ) as local:
        ex = DaskExecutor(local.scheduler_address)
        try:
            tasks = [("a", "a"), ("b", "b")]
            got = dict(ex.run(f"{__name__}:_overlapping_row", tasks, timeout_s=60))
        finally:
            ex.close()
    assert got == {"a": "a", "b": "b"}
    print("after")
    out, err = capsys.readouterr()
    assert out == "driver line\nafter\n"
    assert "row a\n" in err and "row b\n" in err and "warning: row a warns\n" in err
