"""A set of pixels of a big image with constant-time membership and rank (``PixelSet``): for
lookups of a few pixels of a big map without a per-pixel table of the map's depths (the
set itself costs a byte per pixel while it is made, 1/8 byte a pixel kept).

The set is a bitmap of 64-pixel words (an image of n pixels: n / 64 words, 1/8 byte a pixel)
with the running count of members before each word, so a pixel's rank (the members below
it) is a word's count plus the population count of its lower bits: two gathers and a few
integer operations per query, whatever the image's size. Making the set flags its pixels in
a byte per pixel of the image, packed into the bitmap at once (a pass over n bytes: 0.3 ms
for 4 M pixels, cheaper than sorting the 175 k pixels a map's lookups ask for).

Memory: every array of a query's or a set's size comes from ``empty`` (``np.empty`` by
default; a ``Renderer``'s pooled ``empty`` in the shadow maps' lookups, where fresh arrays
of that size page-faulted their memory in again every frame).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Empty = Callable[..., np.ndarray]
"""empty(shape, dtype) -> an uninitialised array (``np.empty``, ``Renderer.empty``)."""

Each = Callable[[Callable[[slice], None]], object]
"""each(work): work(s) called for slices s that cover the pixels once together, in any order
or at once (e.g. ``Renderer.map`` over ``Renderer.chunks``, in threads)."""


class PixelSet:
    """The distinct pixels ``members`` (k,) int64 flat indices, ascending, of an image of
    ``n`` pixels (flat indices 0 .. n - 1; queries may also ask for n itself: the end of the
    image), held as the bitmap ``words`` (n // 64 + 1,) uint64 (pixel p: bit p & 63 of word
    p >> 6) with ``before`` (n // 64 + 1,) int64 the members below each word; made by
    ``of`` or ``ranked``; arrays from ``empty``."""

    def __init__(
        self, words: np.ndarray, before: np.ndarray, members: np.ndarray, empty: Empty = np.empty
    ) -> None:
        self.members = members
        self._words = words
        self._before = before
        self._empty = empty

    @classmethod
    def of(cls, pixels: np.ndarray, n: int, empty: Empty = np.empty) -> PixelSet:
        """The set of ``pixels`` (any order, repeats allowed) in an image of ``n`` pixels."""
        return cls.ranked(pixels, n, empty)[0]

    @classmethod
    def ranked(
        cls, pixels: np.ndarray, n: int, empty: Empty = np.empty, each: Each | None = None
    ) -> tuple[PixelSet, np.ndarray]:
        """(the set of ``pixels`` (k,) int64, any order, repeats allowed, in an image of
        ``n`` pixels; (k,) int64 each pixel's rank in it, its row of ``members``).

        No sort: a flag per pixel of the image (n bytes, from ``empty``: zeroed, set at the
        pixels, packed into the bitmap) and the members written at their ranks, so about
        k + n / 8 operations (a 2048 x 2048 map's 175 k lookups: 1.1 ms, 3.6 ms sorted).
        ``each``: how the per-pixel steps (the flags, the ranks, the members) run over the
        pixels (``Each``; None: all at once), e.g. in threads: a flag or member written
        twice is written with the same value."""
        p = np.asarray(pixels, dtype=np.int64).reshape(-1)
        each = each or (lambda work: work(slice(0, len(p))))
        m = -(-n // 64)  # the words the image's pixels fill (n itself lies in word n // 64)
        flags = empty(64 * m, bool)  # (a 4096 x 4096 map's exactly: the pool's largest)
        flags.fill(False)

        def flag(sl: slice) -> None:
            flags[p[sl]] = True

        each(flag)
        # little bit order: flag 8 j + i is bit i of byte j, so bit p & 63 of word p >> 6
        # once the bytes are read as little-endian words
        words = empty(n // 64 + 1, np.uint64)
        words[:m] = np.packbits(flags, bitorder="little").view("<u8")
        words[m:] = 0
        counts = empty(len(words), np.int64)
        np.copyto(counts, np.bitwise_count(words))
        before = np.cumsum(counts, out=empty(len(counts), np.int64))
        k = int(before[-1])
        before -= counts
        rank, members = empty(len(p), np.int64), empty(k, np.int64)

        def place(sl: slice) -> None:
            _rank(words, before, p[sl], empty, rank[sl])
            members[rank[sl]] = p[sl]  # (every member is one of the pixels: each written)

        each(place)
        return cls(words, before, members, empty), rank

    def contains(self, p: np.ndarray) -> np.ndarray:
        """(q,) bool: whether each of pixels p (q,) int64 is a member."""
        w = np.take(self._words, p >> 6)
        w >>= (p & 63).view(np.uint64)  # (a view, not a copy: 0 .. 63 in either type)
        w &= np.uint64(1)
        return w.astype(bool)

    def rank(self, p: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """(q,) int64: the members below each of pixels p (q,) int64 (a member's row in
        ``members``), into ``out`` (q,) int64 if given (it may be p itself)."""
        return _rank(self._words, self._before, p, self._empty, out)


def _rank(
    words: np.ndarray, before: np.ndarray, p: np.ndarray, empty: Empty, out=None
) -> np.ndarray:
    """(q,) int64: the set bits of bitmap ``words`` below each of pixels p (q,) int64, with
    ``before`` the set bits below each word, into ``out`` (q,) int64 if given (p itself
    too: a block of p is read before its ranks are written).

    A block of ``RANK_BLOCK`` queries at a time, in three scratch rows of the block: they
    stay in the cache, and a lookup's few hundred thousand queries take 2 MB of scratch,
    not five arrays of their size (which pushed a shadow-mapped frame's buffers past the
    pool)."""
    k = len(p)
    out = empty(k, np.int64) if out is None else out
    b = min(k, RANK_BLOCK)
    word, w, low = empty((3, b), np.int64)
    w, low = w.view(np.uint64), low.view(np.uint64)
    count = empty(b, np.uint8)
    for s0 in range(0, k, RANK_BLOCK):
        q, n = p[s0 : s0 + RANK_BLOCK], min(RANK_BLOCK, k - s0)
        wd, wn, lo, o = word[:n], w[:n], low[:n], out[s0 : s0 + n]
        np.right_shift(q, 6, out=wd)
        # (mode "clip": the words asked for exist; it gathers without a buffer)
        words.take(wd, out=wn, mode="clip")
        np.bitwise_and(q, 63, out=lo.view(np.int64))
        np.left_shift(np.uint64(1), lo, out=lo)
        lo -= np.uint64(1)
        wn &= lo
        np.copyto(o, np.bitwise_count(wn, out=count[:n]))
        o += before.take(wd, out=lo.view(np.int64), mode="clip")
    return out


RANK_BLOCK = 1 << 15
"""Queries per block of ``_rank``."""
