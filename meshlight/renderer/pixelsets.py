"""A set of pixels of a big image with constant-time membership and rank (``PixelSet``): for
lookups of a few pixels of a big map without a pass over all of it.

The set is a bitmap of 64-pixel words (an image of n pixels: n / 64 words, 1/8 byte a pixel)
with the running count of members before each word, so a pixel's rank (the members below
it) is a word's count plus the population count of its lower bits: two gathers and a few
integer operations per query, whatever the image's size.
"""

from __future__ import annotations

import numpy as np


class PixelSet:
    """The distinct pixels ``members`` (k,) int64 flat indices, ascending, of an image of
    ``n`` pixels (flat indices 0 .. n - 1; queries may also ask for n itself: the end of the
    image)."""

    def __init__(self, members: np.ndarray, n: int) -> None:
        self.members = members
        self._words = _words(members, n)
        counts = np.bitwise_count(self._words).astype(np.int64)
        self._before = np.cumsum(counts) - counts  # members below each word

    @classmethod
    def of(cls, pixels: np.ndarray, n: int) -> PixelSet:
        """The set of ``pixels`` (any order, repeats allowed) in an image of ``n`` pixels."""
        p = np.asarray(pixels, dtype=np.int64).reshape(-1)
        if n <= np.iinfo(np.int32).max:
            p = p.astype(np.int32)  # (sorted in a third less time than int64)
        p = np.sort(p)
        if len(p):
            keep = np.empty(len(p), dtype=bool)
            keep[0] = True
            np.not_equal(p[1:], p[:-1], out=keep[1:])
            p = p[keep]
        return cls(p.astype(np.int64), n)

    def contains(self, p: np.ndarray) -> np.ndarray:
        """(q,) bool: whether each of pixels p (q,) int64 is a member."""
        w = np.take(self._words, p >> 6)
        w >>= (p & 63).view(np.uint64)  # (a view, not a copy: 0 .. 63 in either type)
        w &= np.uint64(1)
        return w.astype(bool)

    def rank(self, p: np.ndarray) -> np.ndarray:
        """(q,) int64: the members below each of pixels p (q,) int64 (a member's row in
        ``members``)."""
        word = p >> 6
        w = np.take(self._words, word)
        low = np.left_shift(np.uint64(1), (p & 63).view(np.uint64))
        low -= np.uint64(1)
        w &= low
        out = np.bitwise_count(w).astype(np.int64)
        out += np.take(self._before, word)
        return out


def _words(members: np.ndarray, n: int) -> np.ndarray:
    """(n // 64 + 1,) uint64: the bitmap of ``members`` (k,) int64, ascending and distinct."""
    word = members >> 6
    bits = np.left_shift(np.uint64(1), (members & 63).astype(np.uint64))
    words = np.zeros(n // 64 + 1, dtype=np.uint64)
    if len(members):
        # members are ascending and distinct: each word's bits are one run, OR-ed by it
        starts = np.flatnonzero(word[1:] != word[:-1]) + 1
        starts = np.concatenate([[0], starts])
        words[word[starts]] = np.bitwise_or.reduceat(bits, starts)
    return words
