"""The renderer's state, in the open (as nvdiffrast's context object): a ``Renderer`` owns the
memory its frames use and its tuning, and every operation is handed one.

``rasterize(..., renderer=)`` and ``render_mesh(..., renderer=)`` (and ``meshlight.render``)
take a renderer; without one they use the default renderer (``default_renderer``): a pooled
one with the default tuning, or the one a caller made current with
``with renderer.as_default():`` (a context variable, so threads and tasks started elsewhere
keep the process default). The ``Fragments`` a renderer makes keep it, so interpolating and
shading them draw on the same memory and tuning.

State kept here, and only here: the buffer pool (recycled memory, never results), a
cached arange and the helper threads. A big frame gives its freed heap memory back between
stages (``Renderer.trim``). Nothing module-level is mutable except which renderer
is current.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import cache
from typing import TypeVar

import numpy as np

from ..errors import MeshlightError
from .buffers import BufferPool
from .heap import trim
from .tuning import Tuning

T = TypeVar("T")

_IOTA_MAX = 1 << 21  # elements of the cached arange (16 MB)


def _poison(a: np.ndarray) -> None:
    """Fill a with what no correct computation reads before writing: NaN (floats), the most
    negative integer (signed: an impossible index or count), the largest (unsigned), True."""
    kind = a.dtype.kind
    if kind in "fc":
        a.fill(np.nan)
    elif kind == "i":
        a.fill(np.iinfo(a.dtype).min)
    elif kind == "u":
        a.fill(np.iinfo(a.dtype).max)
    elif kind == "b":
        a.fill(True)


@dataclass(frozen=True, eq=False)
class Renderer:
    """Where a renderer's frames get their memory, and how they split their work.

    - ``tuning``: the speed knobs (``Tuning``; they never change the output).
    - ``pool``: the ``BufferPool`` the big per-frame arrays come from (a new one of 64 MB by
      default), or None: plain ``np.empty`` arrays (the pages are then faulted in again
      every frame: slower on small frames, nothing kept between them).
    - ``poison``: fill every array handed out with NaN or a sentinel (see ``_poison``), so
      a computation that reads memory before writing it gives a wrong or non-finite result
      instead of silently reusing an earlier frame's data. For tests: it costs a write of
      every buffer.

    A renderer may be shared by threads (the pool is locked). Images and fragments it
    returns are the caller's: their memory is recycled only once nothing refers to it.
    """

    tuning: Tuning = field(default_factory=Tuning)
    pool: BufferPool | None = field(default_factory=BufferPool)
    poison: bool = False
    _iota: list[np.ndarray] = field(
        default_factory=lambda: [np.arange(0)], init=False, repr=False, compare=False
    )
    _pool_threads: list[tuple[int, ThreadPoolExecutor] | None] = field(
        default_factory=lambda: [None], init=False, repr=False, compare=False
    )
    _pool_lock: threading.Lock = field(
        default_factory=threading.Lock, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        if not isinstance(self.tuning, Tuning):
            raise MeshlightError(
                f"Renderer: tuning must be a meshlight Tuning, got {type(self.tuning).__name__}"
            )
        if self.pool is not None and not isinstance(self.pool, BufferPool):
            raise MeshlightError(
                f"Renderer: pool must be a BufferPool or None, got {type(self.pool).__name__}"
            )

    def empty(self, shape, dtype=np.float64) -> np.ndarray:
        """An array of ``shape`` and ``dtype``, C-contiguous, uninitialised as from
        ``np.empty`` (poisoned if ``poison``), recycled through the pool if there is one."""
        if self.pool is None:
            a = np.empty(shape, dtype)
        else:
            a = self.pool.empty(shape, dtype)
        if self.poison:
            _poison(a)
        return a

    def trim(self, samples: int) -> None:
        """Between two stages of a frame of ``samples`` samples: give the heap's freed
        memory back to the OS if the frame is big (``Tuning.trim_samples``; ``heap.trim``)."""
        if samples >= self.tuning.trim_samples:
            trim()

    def iota(self, n: int) -> np.ndarray:
        """``np.arange(n)`` (intp), read-only, from a cached arange of up to 2^21 elements
        (longer ones are made afresh): a per-frame index array without per-frame memory."""
        if n > _IOTA_MAX:
            return np.arange(n)
        a = self._iota[0]
        if len(a) < n:
            a = np.arange(max(n, 2 * len(a)) if 2 * len(a) <= _IOTA_MAX else n)
            a.flags.writeable = False
            self._iota[0] = a  # (a plain swap: readers keep whichever array they took)
        return a[:n]

    def map(self, work: Callable, items: Sequence, big: bool) -> list:
        """[work(item) for item in items], in up to ``tuning.threads`` threads when the job
        is ``big`` (see ``Tuning``); the results in the items' order either way.

        The calling thread takes items too, and the helpers come from a pool the renderer
        keeps (``_helpers``): starting threads for every call cost more than a small job
        gains. A helper that has not started by the time the items run out is cancelled,
        so a ``map`` inside a ``map``'s work cannot wait on a busy pool."""
        threads = min(self.tuning.threads, len(items)) if big else 1
        if threads <= 1:
            return [work(item) for item in items]
        results = [None] * len(items)
        todo = iter(range(len(items)))  # (next on a range iterator is atomic: the GIL)

        def drain() -> None:
            for i in todo:
                results[i] = work(items[i])

        pool = self._helpers()
        helpers = [pool.submit(drain) for _ in range(threads - 1)]
        try:
            drain()
        finally:
            for h in helpers:
                if not h.cancel():
                    h.result()  # (re-raises a helper's error)
        return results

    def chunks(self, n: int, big: bool) -> list[slice]:
        """Slices of 0 .. n - 1, in order, of at most ``tuning.pixel_chunk`` items: as few as
        that allows, or for a ``big`` job (see ``map``) a multiple of ``tuning.threads`` of
        about equal sizes (2 threads given 3 chunks take as long as for 4: one does two)."""
        count = max(1, -(-n // self.tuning.pixel_chunk))
        if big:
            count = -(-count // self.tuning.threads) * self.tuning.threads
        cuts = [n * i // count for i in range(count + 1)]
        return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]

    def later(self, work: Callable[[], T], big: bool) -> Callable[[], T]:
        """A function giving ``work()`` (called from one thread at a time): for a ``big``
        job, with ``tuning.threads`` > 1, started now in a helper thread while the caller
        goes on; else run at the first call. Either way it runs once, and a job no helper
        has started by the time it is asked for runs in the caller (so a helper asking for
        it cannot wait on itself)."""
        done: list = []
        if not big or self.tuning.threads <= 1:
            future = None
        else:
            future = self._helpers().submit(work)

        def result() -> T:
            if not done:
                done.append(work() if future is None or future.cancel() else future.result())
            return done[0]

        return result

    def _helpers(self) -> ThreadPoolExecutor:
        """The renderer's helper threads (``tuning.threads`` - 1 of them, made on first use
        and again in a forked child, which has none of its parent's threads; they end when
        the renderer is collected)."""
        with self._pool_lock:
            pid, pool = self._pool_threads[0] or (None, None)
            if pid != os.getpid():
                pool = ThreadPoolExecutor(
                    max(1, self.tuning.threads - 1), thread_name_prefix="meshlight"
                )
                self._pool_threads[0] = (os.getpid(), pool)
            return pool

    @contextmanager
    def as_default(self) -> Iterator[Renderer]:
        """Make this the default renderer (``default_renderer``) inside a ``with`` block:
        ``meshlight.render`` and the other public functions called there use it."""
        token = _CURRENT.set(self)
        try:
            yield self
        finally:
            _CURRENT.reset(token)


_CURRENT: ContextVar[Renderer | None] = ContextVar("meshlight_renderer", default=None)


@cache
def _process_default() -> Renderer:
    return Renderer()


def default_renderer() -> Renderer:
    """The renderer the public functions use when given none: the one made current by
    ``Renderer.as_default``, else the process's own (pooled, default tuning, made on first
    use)."""
    current = _CURRENT.get()
    return _process_default() if current is None else current
