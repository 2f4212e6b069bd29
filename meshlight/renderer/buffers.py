"""Recycled memory for the renderer's big per-frame arrays (images, per-pixel fragment arrays,
scratch): a bounded pool (``BufferPool``, at most 64 MB by default).

A pool holds memory, not results: what it hands out is uninitialised, as from ``np.empty``,
so no output depends on it (a ``Renderer`` with ``poison=True`` fills every array it hands
out with NaN or a sentinel, so tests catch a read before a write). It exists because glibc
returns freed heap memory to the OS after each frame, and page-faulting it back in cost up
to a third of a small frame (benchmarks/render.py prints the faults per frame). A pool
belongs to a ``Renderer`` (``context.py``); there is no module-level pool.
"""

from __future__ import annotations

import math
import sys
import threading

import numpy as np

# the item size of each dtype argument ``BufferPool.empty`` was given (a type, a dtype, a
# name: hashable; a handful in a process)
_ITEM_SIZES: dict = {}


class BufferPool:
    """Recycled memory for big arrays that every frame makes again.

    glibc gives freed heap memory back to the OS after a frame, so the next frame's arrays
    page-fault their memory in again (about 2.5 us per 4 kB page here: a third of a small
    frame). ``empty`` hands out arrays (views) of buffers the pool keeps, and a buffer is
    handed out again only when no array refers to it any more: its reference count (CPython)
    is back to the pool's own, so nobody can see its memory change. Arrays are therefore
    safe to keep (an Image, a Fragments record): a kept buffer is simply not reused.

    Bounds: only requests of ``min_bytes`` to ``max_bytes // 4`` are pooled (others are plain
    ``np.empty``); the pool refers to at most ``max_bytes`` of buffers (in use or idle),
    dropping the least recently used idle ones first and forgetting in-use ones (their owners
    keep them) when a new buffer would not fit. A buffer serves requests from 4/5 of its
    size up to its size. Thread-safe (one lock around the search). ``recycles``: False
    where reference counts do not behave as CPython 3.11's (checked at start); the pool then
    hands out plain ``np.empty`` arrays, correct but with the page faults back.
    """

    def __init__(self, max_bytes: int = 64 << 20, min_bytes: int = 128 << 10):
        self.max_bytes = max_bytes
        self.min_bytes = min_bytes
        self._lock = threading.Lock()
        self._buffers: list[np.ndarray] = []  # flat uint8, least recently used first
        self._sizes: list[int] = []  # their sizes in bytes, in the same order
        # the count of a buffer only the list refers to, as ``_free`` sees it (2 on CPython
        # 3.11: the list's and the argument's), measured rather than assumed, and checked to
        # grow by one for each further reference
        probe = np.empty(1, np.uint8)
        self._buffers.append(probe)
        held = self._count(0)
        del probe
        self._idle = self._count(0)
        self._buffers.pop()
        # where counts do not tell (another interpreter), the pool hands out plain arrays
        self.recycles = held == self._idle + 1

    def _count(self, i: int) -> int:
        return sys.getrefcount(self._buffers[i])

    def _free(self, i: int) -> bool:
        return self._count(i) == self._idle

    def empty(self, shape, dtype=np.float64) -> np.ndarray:
        """An uninitialised C-contiguous array of ``shape`` and ``dtype`` (as ``np.empty``)."""
        # (a frame makes 35-60 of these, most of them small: the common cases tested first,
        # the item size from a table rather than np.dtype, a size given as an int without
        # math.prod: a small request 3.3-4.2 -> ~1.5 us, of a 1 x 1 frame's ~800 us)
        try:
            item = _ITEM_SIZES.get(dtype)
        except TypeError:  # an unhashable spec (a list or dict of fields): no table entry
            item = np.dtype(dtype).itemsize
        if item is None:
            item = _ITEM_SIZES.setdefault(dtype, np.dtype(dtype).itemsize)
        if type(shape) is int:
            nbytes = shape * item
        else:
            if type(shape) is not tuple:
                shape = (shape,) if isinstance(shape, int | np.integer) else tuple(shape)
            nbytes = math.prod(shape) * item
        if nbytes < self.min_bytes or nbytes > self.max_bytes // 4 or not self.recycles:
            return np.empty(shape, dtype)
        if type(shape) is not tuple:
            shape = (shape,)
        dtype = np.dtype(dtype)
        top = nbytes + nbytes // 4 + 4096
        with self._lock:
            # the smallest free buffer that fits, the least recently used of equal ones; the
            # sizes are searched first (a list of ints: a frame's 150 requests over 60
            # buffers cost 3.5 ms when every buffer's size and count were read)
            best, best_size = -1, 0
            fits = [i for i, size in enumerate(self._sizes) if nbytes <= size <= top]
            for i in fits:  # (no loop variable may refer to a buffer)
                size = self._sizes[i]
                if (best < 0 or size < best_size) and self._free(i):
                    best, best_size = i, size
            if best < 0:
                buf = np.empty(-(-nbytes // 4096) * 4096, np.uint8)
                self._make_room(buf.nbytes)
            else:
                buf = self._buffers.pop(best)
                self._sizes.pop(best)
            self._buffers.append(buf)
            self._sizes.append(buf.nbytes)
            return buf[:nbytes].view(dtype).reshape(shape)

    def _make_room(self, nbytes: int) -> None:
        """Forget buffers (idle ones first, least recently used first) until ``nbytes``
        more fit under ``max_bytes``."""
        total = sum(self._sizes) + nbytes
        if total <= self.max_bytes:
            return
        n = len(self._buffers)
        idle = [i for i in range(n) if self._free(i)]
        drop = set()
        for i in idle + [i for i in range(n) if i not in set(idle)]:
            if total <= self.max_bytes:
                break
            total -= self._sizes[i]
            drop.add(i)
        self._buffers[:] = [b for i, b in enumerate(self._buffers) if i not in drop]
        self._sizes[:] = [s for i, s in enumerate(self._sizes) if i not in drop]

    def held_bytes(self) -> int:
        """Bytes of the buffers the pool refers to (in use or idle)."""
        with self._lock:
            return sum(self._sizes)

    def clear(self) -> None:
        """Forget every buffer (in-use ones stay with their owners)."""
        with self._lock:
            self._buffers.clear()
            self._sizes.clear()
