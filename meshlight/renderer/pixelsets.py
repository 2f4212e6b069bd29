"""A set of pixels of a big image with constant-time membership and rank (``PixelSet``): for
lookups of a few pixels of a big map without a pass over all of it.

The set is a bitmap of 64-pixel words (an image of n pixels: n / 64 words, 1/8 byte a pixel)
with the running count of members before each word, so a pixel's rank (the members below
it) is a word's count plus the population count of its lower bits: two gathers and a few
integer operations per query, whatever the image's size.

Memory: every array of a query's or a set's size comes from ``empty`` (``np.empty`` by
default; a ``Renderer``'s pooled ``empty`` in the shadow maps' lookups, where fresh arrays
of that size page-faulted their memory in again every frame).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Empty = Callable[..., np.ndarray]
"""empty(shape, dtype) -> an uninitialised array (``np.empty``, ``Renderer.empty``)."""


class PixelSet:
    """The distinct pixels ``members`` (k,) int64 flat indices, ascending, of an image of
    ``n`` pixels (flat indices 0 .. n - 1; queries may also ask for n itself: the end of the
    image); arrays from ``empty``."""

    def __init__(self, members: np.ndarray, n: int, empty: Empty = np.empty) -> None:
        self.members = members
        self._empty = empty
        self._words = _words(members, n, empty)
        counts = empty(len(self._words), np.int64)
        np.copyto(counts, np.bitwise_count(self._words))
        self._before = np.cumsum(counts, out=empty(len(counts), np.int64))
        self._before -= counts  # members below each word

    @classmethod
    def of(cls, pixels: np.ndarray, n: int, empty: Empty = np.empty) -> PixelSet:
        """The set of ``pixels`` (any order, repeats allowed) in an image of ``n`` pixels."""
        p = np.asarray(pixels).reshape(-1)
        # int32 for images below 2^31 pixels: sorted in a third less time than int64
        q = empty(len(p), np.int32 if n <= np.iinfo(np.int32).max else np.int64)
        np.copyto(q, p, casting="unsafe")
        q.sort()  # (in place: np.sort's copy and sort)
        if len(q):
            keep = empty(len(q), bool)
            keep[0] = True
            np.not_equal(q[1:], q[:-1], out=keep[1:])
            q = np.compress(keep, q, out=empty(int(np.count_nonzero(keep)), q.dtype))
        members = empty(len(q), np.int64)
        np.copyto(members, q)
        return cls(members, n, empty)

    def contains(self, p: np.ndarray) -> np.ndarray:
        """(q,) bool: whether each of pixels p (q,) int64 is a member."""
        w = np.take(self._words, p >> 6)
        w >>= (p & 63).view(np.uint64)  # (a view, not a copy: 0 .. 63 in either type)
        w &= np.uint64(1)
        return w.astype(bool)

    def rank(self, p: np.ndarray) -> np.ndarray:
        """(q,) int64: the members below each of pixels p (q,) int64 (a member's row in
        ``members``)."""
        empty, k = self._empty, len(p)
        word = np.right_shift(p, 6, out=empty(k, np.int64))
        # (mode "clip": the words asked for exist; it gathers without a buffer)
        w = np.take(self._words, word, out=empty(k, np.uint64), mode="clip")
        low = np.bitwise_and(p, 63, out=empty(k, np.int64)).view(np.uint64)
        np.left_shift(np.uint64(1), low, out=low)
        low -= np.uint64(1)
        w &= low
        out = empty(k, np.int64)
        np.copyto(out, np.bitwise_count(w, out=empty(k, np.uint8)))
        out += np.take(self._before, word, out=empty(k, np.int64), mode="clip")
        return out


def _words(members: np.ndarray, n: int, empty: Empty = np.empty) -> np.ndarray:
    """(n // 64 + 1,) uint64: the bitmap of ``members`` (k,) int64, ascending and distinct."""
    k = len(members)
    word = np.right_shift(members, 6, out=empty(k, np.int64))
    bits = np.bitwise_and(members, 63, out=empty(k, np.int64)).view(np.uint64)
    np.left_shift(np.uint64(1), bits, out=bits)
    words = empty(n // 64 + 1, np.uint64)
    words.fill(0)
    if k:
        # members are ascending and distinct: each word's bits are one run, OR-ed by it
        starts = np.flatnonzero(word[1:] != word[:-1]) + 1
        starts = np.concatenate([[0], starts])
        words[word[starts]] = np.bitwise_or.reduceat(bits, starts)
    return words
