"""Work queued behind the caller on one thread of its own, for a row's metrics.

A study row renders the same image several times for its timings; its metrics (luminance,
blurs, errors) are queued here after the first render and run while the caller renders on
(NumPy and SciPy release the GIL). Whoever asks for a value first gets it: the thread's
result, or, if the thread has not begun it, the function computed by the caller.

A row that fails (its time limit, an error) leaves work in the queue that nobody will ask
for; ``drop_queued`` cancels it, so it does not run into the next row's time.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from functools import cache
from typing import Any

THREAD_NAME = "meshlight-behind"

_queued: set[Future] = set()
_queued_lock = threading.Lock()


def later(fn: Callable[[], Any]) -> Callable[[], Any]:
    """Queue ``fn()`` on the one thread of ``pool`` and return the function that gives its
    value (or raises its error): the thread's result, or, if the thread has not begun it,
    ``fn()`` computed there and then by the first caller (any thread), once."""
    future = pool().submit(fn)
    with _queued_lock:
        _queued.add(future)
    future.add_done_callback(_forget)
    lock = threading.Lock()
    got: list[tuple[bool, Any]] = []

    def value():
        with lock:
            if not got:
                try:
                    got.append((True, fn() if future.cancel() else future.result()))
                except Exception as exc:
                    got.append((False, exc))
        ok, v = got[0]
        if not ok:
            raise v
        return v

    return value


def drop_queued() -> int:
    """Cancel the queued work the thread has not begun (what it is running finishes);
    returns how many were cancelled. A value asked for later is then computed by its
    caller, so nothing is lost but the time."""
    with _queued_lock:
        waiting = list(_queued)
    return sum(f.cancel() for f in waiting)


def _forget(future: Future) -> None:
    with _queued_lock:
        _queued.discard(future)


@cache
def pool() -> ThreadPoolExecutor:
    """The one thread of ``later``, started once (a new thread per row waits to be
    scheduled on a busy machine)."""
    return ThreadPoolExecutor(1, thread_name_prefix=THREAD_NAME)
