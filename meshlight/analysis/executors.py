"""Where study rows run: local worker processes or a Dask cluster.

Both executors take a row function by its dotted name (``"package.module:function"``, so any
process can import it), a list of ``(key, task)`` pairs, and yield ``(key, outcome)`` as rows
finish, in completion order: ``outcome`` is what the function returned, or a ``RowFailure``
when the row never returned (its process died, it passed its time limit, the cluster lost it).
Rows are independent, so a row's numbers do not depend on where or in which order it ran.

- ``LocalExecutor(jobs)``: ``jobs`` worker processes (fresh interpreters, so no state leaks
  from the driver and a driver script needs no ``if __name__ == "__main__"`` guard). Rows
  whose tasks (dicts) share an ``"affinity"`` go to one worker one after the other where
  the workers allow (``_take``), so what a worker keeps from one row serves the next. A row's
  time limit starts when it is sent to a worker that has imported its functions (start-up
  never counts); a row past it is stopped by killing its worker, which is replaced; a worker
  that dies takes only its current row with it (one that dies starting, the next row).
  Workers run in their own session and ignore SIGINT (Ctrl-C is the driver's to handle: it
  stops them), and exit on their own when the driver disappears (killed, even with SIGKILL).
- ``DaskExecutor(address)``: ``"tcp://HOST:8786"`` joins a running scheduler, ``"local:N"``
  starts a LocalCluster of N single-threaded worker processes on 127.0.0.1. Dask reschedules
  the rows of a lost worker; a row lost too often comes back as a ``RowFailure``. Dask cannot
  stop a running task, so there the time limit is the row function's own (checked between
  stages).

On either, what a row prints goes to stderr and its warnings are one line each (a local
worker's stdout is the driver's, the command's data: ``--json``).
"""

from __future__ import annotations

import importlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from collections import deque
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from ..errors import MeshlightError
from ..extras import require
from ..renderer.tuning import CORES_ENV, available_cores

#: a row's worker is killed this long after the row's time limit (at most the limit itself),
#: so a row function that checks its own deadline can report first
GRACE_S = 5.0
#: a worker that has not imported its functions by then is taken for lost
START_LIMIT_S = 120.0


@dataclass(frozen=True)
class RowFailure:
    """A row that did not return: ``status`` "error" | "timeout", and why."""

    status: str
    message: str


def resolve(name: str):
    """The function named ``"package.module:function"``."""
    module, _, attr = name.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise MeshlightError(
            f"row function {name!r} cannot be imported ({exc}); it must be "
            "'package.module:function' importable by every worker"
        ) from None


# ---- local processes ---------------------------------------------------------------------------
def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(3)


def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    """A worker's warnings as the command line shows its own: ``warning: <message>``, one
    line on stderr (not Python's file path, line number and source line)."""
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr, flush=True)


def worker_main(fd: int, fn_name: str, parent: int, *preload: str) -> None:
    """A worker process's loop (started by LocalExecutor): import ``fn_name`` and the
    functions named in ``preload``, say so (``"ready"``), then receive ``(key, task)`` on
    the connection ``fd`` and send back ``(key, ("ok", result) | ("error", message))``.
    What a row prints goes to stderr: the driver's stdout is the command's data."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    warnings.showwarning = _warning_line
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    conn = Connection(fd)
    fn = resolve(fn_name)
    for name in preload:
        resolve(name)
    conn.send(_READY)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:  # done: leave without the interpreter's teardown (a tenth of a
            sys.stdout.flush()  # second of the driver's wait after the last row)
            sys.stderr.flush()
            os._exit(0)
        key, task = msg
        try:
            out: Any = ("ok", fn(task))
        except Exception as exc:  # the row function should catch its own; this is the net
            out = ("error", f"{type(exc).__name__}: {exc}")
        try:
            conn.send((key, out))
        except (BrokenPipeError, OSError):
            return


_READY = "ready"


class _Worker:
    """One worker: a fresh ``python -c`` process (it never re-runs the driver's __main__, as
    multiprocessing's spawn would) talking over a socket pair; it sees the driver's sys.path,
    so row functions the driver can import, the worker can too. It is ``ready`` once it has
    imported its functions: a row's time limit starts when the row is sent to a ready
    worker, so an interpreter's start-up never counts against a row."""

    def __init__(self, fn_name: str, preload: Sequence[str] = (), cores: int | None = None):
        ours, theirs = socket.socketpair()
        code = (
            "import sys; from meshlight.analysis.executors import worker_main; "
            "worker_main(int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), *sys.argv[4:])"
        )
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        if cores is not None:
            env[CORES_ENV] = str(cores)
        self.process = subprocess.Popen(
            [sys.executable, "-c", code, str(theirs.fileno()), fn_name, str(os.getpid()), *preload],
            pass_fds=(theirs.fileno(),),
            env=env,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # a terminal's Ctrl-C reaches the driver only
        )
        theirs.close()
        self.conn = Connection(ours.detach())
        self.ready = False
        self.key: str | None = None
        self.group: str | None = None  # the affinity of its latest row
        self.told = False  # asked to leave
        self.started = time.monotonic()  # of the process, then of its current row

    def tell_stop(self) -> None:
        """Ask the worker to leave (``stop`` waits for it)."""
        if not self.told:
            self.told = True
            try:
                self.conn.send(None)
            except OSError:
                pass

    def stop(self, kill: bool = False) -> None:
        if self.process.poll() is None and not kill:
            self.tell_stop()
            try:
                self.process.wait(1.0)
            except subprocess.TimeoutExpired:
                pass
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        self.conn.close()


def _affinity(task: Any) -> str | None:
    return task.get("affinity") if isinstance(task, dict) else None


def _take(pending: deque, group: str | None, busy: set) -> tuple[str, Any]:
    """Remove and return the next ``(key, task)`` for a worker whose latest row had the
    affinity ``group``: the first pending row of that group, else the first of a group no
    other worker is on (``busy``), else the first pending row. Rows of one affinity (a
    tessellation's) so run one after the other on one worker, where its caches (the
    prepared mesh, the images already compared) serve them; a worker with no group of its
    own left helps with another's, so none idles."""
    pick = None
    if group is not None:
        pick = next((i for i, (_, t) in enumerate(pending) if _affinity(t) == group), None)
    if pick is None:
        pick = next((i for i, (_, t) in enumerate(pending) if _affinity(t) not in busy), 0)
    item = pending[pick]
    del pending[pick]
    return item


class LocalExecutor:
    """Rows on ``jobs`` local worker processes (see the module docstring)."""

    def __init__(self, jobs: int = 1):
        if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
            raise MeshlightError(f"--jobs must be a positive integer, got {jobs!r}")
        self.jobs = jobs
        self.description = f"{jobs} local process{'es' if jobs > 1 else ''}"
        #: each worker's share of the cores (its threads: the metrics' filters, the renderer's)
        self.cores = max(1, available_cores() // jobs)

    def run(
        self,
        fn_name: str,
        tasks: Sequence[tuple[str, Any]],
        timeout_s: float,
        preload: Sequence[str] = (),
    ) -> Iterator[tuple[str, Any]]:
        """Yield ``(key, result | RowFailure)`` as rows finish; the workers live only as long
        as this generator (closing it, or an exception in the consumer, stops them).
        ``preload``: more functions (``package.module:function``) each worker imports
        before its first row, outside the rows' time limits."""
        pending = deque(tasks)
        n = min(self.jobs, len(pending))
        workers: list[_Worker | None] = [_Worker(fn_name, preload, self.cores) for _ in range(n)]
        limit = timeout_s + min(GRACE_S, timeout_s)

        def dispatch() -> None:
            for w in workers:
                if w is not None and w.ready and w.key is None and pending:
                    busy = {o.group for o in workers if o is not None and o.key is not None}
                    key, task = _take(pending, w.group, busy)
                    w.conn.send((key, task))
                    w.key, w.started, w.group = key, time.monotonic(), _affinity(task)

        try:
            while pending or any(w.key is not None for w in workers):
                dispatch()
                now = time.monotonic()
                deadlines = [
                    w.started + (limit if w.ready else START_LIMIT_S)
                    for w in workers
                    if w.key is not None or not w.ready
                ]
                wait_s = max(0.0, min(deadlines, default=now + 1.0) - now)
                listen = [w.conn for w in workers if w.key is not None or not w.ready]
                ready = set(wait(listen, timeout=min(wait_s, 1.0) + 0.01))
                finished: list[tuple[str, Any]] = []
                for i, w in enumerate(workers):
                    if w is None:
                        continue
                    if not w.ready:
                        failure = self._start(w, w.conn in ready)
                        if failure is not None and pending:
                            key, _ = pending.popleft()  # each failed start costs one row
                            finished.append((key, RowFailure("error", failure)))
                        if failure is not None:
                            workers[i] = self._replace(fn_name, w, bool(pending), preload)
                        continue
                    if w.key is None:
                        continue
                    key = w.key
                    if w.conn in ready:
                        try:
                            got_key, (kind, value) = w.conn.recv()
                        except (EOFError, OSError):
                            code = w.process.wait()
                            died = RowFailure("error", f"worker process died (exit code {code})")
                            finished.append((key, died))
                            workers[i] = self._replace(fn_name, w, bool(pending), preload)
                            continue
                        w.key = None
                        finished.append(
                            (got_key, value if kind == "ok" else RowFailure("error", value))
                        )
                    elif time.monotonic() > w.started + limit:
                        late = f"passed its time limit of {timeout_s:g} s; stopped"
                        finished.append((key, RowFailure("timeout", late)))
                        workers[i] = self._replace(fn_name, w, bool(pending), preload)
                workers = [w for w in workers if w is not None]
                # the freed workers take their next rows before the consumer handles these
                # (writes a row's files, encodes its PNGs): they need not wait for it
                dispatch()
                yield from finished
        finally:
            for w in workers:  # every idle one told first: they leave side by side
                if w is not None and w.key is None and w.ready:
                    w.tell_stop()
            for w in workers:
                if w is not None:
                    w.stop(kill=w.key is not None or not w.ready)

    @staticmethod
    def _start(worker: _Worker, readable: bool) -> str | None:
        """Follow a starting worker: ready (None), or why it will not be (its start failed)."""
        if readable:
            try:
                worker.ready = worker.conn.recv() == _READY
            except (EOFError, OSError):
                return f"worker process died while starting (exit code {worker.process.wait()})"
            if not worker.ready:
                return "worker process sent something else than ready"
        elif time.monotonic() > worker.started + START_LIMIT_S:
            return f"worker process did not start within {START_LIMIT_S:g} s"
        return None

    def _replace(self, fn_name: str, worker: _Worker, needed: bool, preload=()) -> _Worker | None:
        """Kill a lost worker; start a new one only if rows are still waiting."""
        worker.stop(kill=True)
        return _Worker(fn_name, preload, self.cores) if needed else None

    def close(self) -> None:
        """Nothing outlives ``run``; here for symmetry with DaskExecutor."""


# ---- Dask ----------------------------------------------------------------------------------------
#: ``depth`` > 0 in a thread while it runs a Dask row
_in_row = threading.local()
_install_lock = threading.Lock()


def _row_thread() -> bool:
    return getattr(_in_row, "depth", 0) > 0


class _RowStdout:
    """``sys.stdout`` of a process that runs Dask rows: a row's thread writes to stderr,
    every other thread (the driver's, when the workers share its process) to the stdout this
    replaced. Set once and never undone, unlike ``redirect_stdout`` per row, which is
    process-wide: rows overlapping on a worker's threads restored it out of order (leaving
    stdout on stderr), and a row on an in-process worker sent the driver's output away."""

    def __init__(self, stdout):
        self.stdout = stdout

    def _target(self):
        return sys.stderr if _row_thread() else self.stdout

    def write(self, text: str) -> int:
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def __getattr__(self, name: str):  # (writelines, buffer, fileno, encoding, isatty...)
        return getattr(self._target(), name)


class _RowWarnings:
    """``warnings.showwarning`` likewise: one line on stderr (``_warning_line``) for a row's
    thread, the replaced function for any other."""

    def __init__(self, showwarning):
        self.showwarning = showwarning

    def __call__(self, message, category, filename, lineno, file=None, line=None) -> None:
        show = _warning_line if _row_thread() else self.showwarning
        show(message, category, filename, lineno, file, line)


class _RowStart(Warning):
    """Never raised. Its filter, added again at each row's start (``append=True``: it is
    there once), is the public way to tell ``warnings`` its filters changed, which forgets
    the warnings already shown: each row shows its own, as when each ran in its own
    ``catch_warnings``."""


@contextmanager
def _row_output() -> Iterator[None]:
    """The current thread's prints to stderr and warnings in one line, inside the block
    (``_RowStdout``, ``_RowWarnings`` put in place first if someone replaced them)."""
    with _install_lock:
        if not isinstance(sys.stdout, _RowStdout):
            sys.stdout = _RowStdout(sys.stdout)
        if not isinstance(warnings.showwarning, _RowWarnings):
            warnings.showwarning = _RowWarnings(warnings.showwarning)
        warnings.simplefilter("ignore", _RowStart, append=True)
    _in_row.depth = getattr(_in_row, "depth", 0) + 1
    try:
        yield
    finally:
        _in_row.depth -= 1


def dask_row(fn_name: str, task: Any) -> Any:
    """``fn_name``'s result for ``task`` on a Dask worker, printing to stderr and warning in
    one line as ``worker_main``'s rows do (a local:N worker's stdout is the driver's), on
    any of the worker's threads, and leaving the driver's own output alone when the worker
    runs in its process."""
    with _row_output():
        return resolve(fn_name)(task)


@contextmanager
def _sigint_ignored():
    """SIGINT ignored inside the block (main thread only: elsewhere signals cannot be set)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class DaskExecutor:
    """Rows as Dask tasks (see the module docstring). ``address``: ``"tcp://HOST:PORT"`` or
    ``"local:N"``."""

    def __init__(self, address: str):
        require("distributed", "--dask")
        from distributed import Client, LocalCluster

        self.cluster = None
        if address.startswith("local:"):
            n = address.partition(":")[2]
            if not n.isdigit() or int(n) < 1:
                raise MeshlightError(
                    f"--dask {address!r}: local:N needs a positive number of workers N"
                )
            # "port 8787 in use": it takes another, quietly; the worker processes start with
            # SIGINT ignored (inherited), so a terminal's Ctrl-C is the driver's to handle
            with warnings.catch_warnings(), _sigint_ignored():
                warnings.filterwarnings("ignore", message="Port .* is already in use")
                self.cluster = LocalCluster(
                    n_workers=int(n),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                )
            self.client = Client(self.cluster)
            self.description = f"a local Dask cluster of {n} worker processes"
        elif "://" in address:
            from urllib.parse import urlsplit

            try:
                port = urlsplit(address).port
            except ValueError as exc:  # a port past 65535 waited 30 s for the connection
                raise MeshlightError(
                    f"--dask {address!r}: {exc}; give tcp://HOST:PORT, the port 1 to 65535"
                ) from None
            if port == 0:
                raise MeshlightError(f"--dask {address!r}: port 0; give the scheduler's port")
            try:
                self.client = Client(address, timeout=30)
            except ValueError as exc:  # distributed's word for an unknown scheme such as bogus://
                raise MeshlightError(
                    f"--dask {address!r}: {exc}; give tcp://HOST:PORT or local:N"
                ) from None
            except (OSError, TimeoutError) as exc:
                raise MeshlightError(
                    f"--dask {address}: cannot reach the Dask scheduler ({exc}); is "
                    "`dask scheduler` running there and the port open?"
                ) from None
            self.description = f"the Dask scheduler at {address}"
        else:
            raise MeshlightError(
                f"--dask {address!r}: give a scheduler address tcp://HOST:PORT or local:N"
            )

    def run(
        self,
        fn_name: str,
        tasks: Sequence[tuple[str, Any]],
        timeout_s: float,
        preload: Sequence[str] = (),
    ) -> Iterator[tuple[str, Any]]:
        """Yield ``(key, result | RowFailure)`` as the cluster finishes rows (``preload`` is
        for local workers: a Dask worker imports a row's functions with its first row)."""
        require("distributed", "--dask")
        from distributed import as_completed

        resolve(fn_name)  # (here first: a name no process can import is the driver's error)
        futures = {
            self.client.submit(dask_row, fn_name, task, key=f"meshlight-row-{key}", pure=False): key
            for key, task in tasks
        }
        try:
            for fut in as_completed(list(futures)):
                key = futures[fut]
                if fut.status == "finished":
                    yield key, fut.result()
                else:
                    exc = fut.exception()
                    yield (
                        key,
                        RowFailure("error", f"lost on the cluster: {type(exc).__name__}: {exc}"),
                    )
                fut.release()
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(jobs: int = 1, dask: str | None = None):
    """``DaskExecutor(dask)`` when ``dask`` is given, else ``LocalExecutor(jobs)``."""
    return DaskExecutor(dask) if dask else LocalExecutor(jobs)
