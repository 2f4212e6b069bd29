"""The ``Fragments`` record: what the rasterizer saw at the pixel centres, and its evaluation.

The rasterizer (``raster.py``) resolves visibility and hands on, per covered pixel, only its
winning triangle, and per visible triangle planes in the pixel coordinates (``planes.py``).
Everything per pixel (barycentrics, depth, interpolated attributes, colours) is a plane
evaluated here, once per covered pixel (``Fragments.evaluate``), in the rasterizer's pixel
order. Interpolation (``interpolate.py``) and the shaders only build planes and evaluate them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from .context import Renderer
from .planes import (
    column_table,
    depth_plane,
    pixel_rows_columns,
    plane_at,
    plane_from_table,
)

_AT_ONCE = 1024  # covered pixels up to which ``Fragments.evaluate`` does all planes at once
# ``Fragments.evaluate`` tabulates q0 + c q1 when the tables have at most 1 / _TABLE_SHARE
# as many entries as there are covered pixels (each costs a few passes over its entries)
# and at most _TABLE_ENTRIES (256 kB: gathers from them stay in the cache; 275 k entries at
# 2048 x 2048 made the evaluation 1.08x as long as without them)
_TABLE_SHARE = 4
_TABLE_ENTRIES = 1 << 15
# ``Fragments.evaluate`` works run by run (``_span_runs``) where the runs are at most 1 /
# RUN_SHARE of the covered pixels
RUN_SHARE = 8
# ... and planes without a denominator only where the runs are at most 1 / PLAIN_RUN_SHARE
# of the pixels: three such planes (Phong's normals) of runs of 13 pixels took 2.42 instead
# of 2.22 ms pixel by pixel (level 3 at 512^2), of 95 pixels 1.58 instead of 1.72 (level 0).
# A frame evaluated in threads (``big``) takes the runs at RUN_SHARE too: its tables and
# runs are made in one thread before the threaded part, yet at 2048^2 level 5 (runs of ~13
# pixels) the run path took 34-45 ms CPU and wall against 54-60 ms threaded pixel by pixel
# (whose second thread gained nothing with the other core taken: load 1.4-1.6), and with a
# free core it would still be ahead (4.6 ms of set-up in one thread, then half of the rest)
PLAIN_RUN_SHARE = 32
GATHERED_HEAD = 4096
"""Pixels before the span passes up to which ``Fragments.key_runs`` gathers their keys
instead of finding their stretches and searching each (a 512^2 frame of 16 spheres: 36
pixels in 13 stretches, 208 searches in 13 calls; the gather and comparison of 4 k pixels
cost about what a few of those calls do, cold in a frame)."""


@dataclass(frozen=True, eq=False)
class Fragments:
    """What the rasterizer saw at the pixel centres of a ``height`` x ``width`` image.

    Stored per covered pixel (P of them, in the rasterizer's order: by pass, small-box
    centres then spans triangle by triangle, the same for any number of threads; all
    per-pixel results of interpolation and shading come in this order):
    - ``pixels`` (P,) int64 flat indices r * width + c, each covered pixel once;
    - ``pixel_tri`` (P,) int64 the visible triangle: a row of the triangle tables below
      (built on first use where the rasterizer kept it by spans: ``head_tri``, ``span_tri``).

    And per visible triangle (T of them: those that won at least one pixel; a clipped face
    can give several), planes in the pixel column c and row r, a plane q (3, T) standing for
    q[0] + c q[1] + r q[2]:
    - ``tri_face`` (T,) int64 the mesh face, ``tri_corners`` (3, T) int64 its corners
      (faces[tri_face].T), ``tri_back`` (T,) bool clockwise in GL's window;
    - ``tri_persp`` (3, 3, T) float64: perspective-correct barycentrics are
      tri_persp[k] / sum_j tri_persp[j] (the numerators carry the corners' 1 / w_clip), with
      respect to the original face's corners (clipping and winding undone);
    - ``tri_screen`` (3, 3, T) float64 (built on first use): corner k's screen-linear
      barycentric plane, tri_persp[k] / tri_iw[k], except for the triangles ``clip_rows``
      (c,) that came out of clipping, whose planes are ``clip_screen`` (3, 3, c);
    - ``tri_iw`` (3, T) float64 the corners' 1 / w_clip;
    - ``tri_depth`` (3, T) float64 (built on first use): GL window z, linear in window
      space, from ``vertex_z`` (n,) the vertices' window z and the screen planes, except for
      the ``clip_rows``, whose planes are ``clip_depth`` (3, c).

    Derived per pixel (on first use): ``pixel_face`` (P,) int64, ``pixel_bary`` (3, P)
    float32 perspective-correct barycentrics (row k = corner k of the original face, even
    where it was clipped), ``pixel_bary_screen`` (3, P) float32 screen-linear ones,
    ``pixel_depth`` (P,) float32 window z in [0, 1], ``pixel_front`` (P,) bool; and as full
    images: ``face_id`` (H, W) int64 (-1 where empty), ``bary`` and ``bary_screen``
    (H, W, 3) float32 (0 where empty), ``depth`` (H, W) float32 (1 where empty),
    ``front_facing`` (H, W) bool, ``mask`` (H, W) bool.

    ``renderer``: the ``Renderer`` that rasterized them; its memory and tuning serve their
    evaluation too.

    ``pixel_rows`` (height * width,) intp or None: every pixel's row of ``pixels`` (P where
    none covers it), when the rasterizer made it (its test that no pixel had two candidates,
    on images small enough to be composed by one gather): the compositor's map, in this
    order only (a reordered record has none).

    ``span_bounds`` (s + 1,) int64 or None: b_0 <= ... <= b_s = P, where the pixels of the
    rasterizer's span passes start and end: ``pixel_tri`` rises within each pass b_i ..
    b_{i+1}; the pixels before b_0 (the small boxes' centres, centre by centre) are in no
    order it states. None where it did not say (a reordered record, a depth test that
    dropped candidates): ``key_runs`` then finds where ``pixel_tri`` rises itself.

    ``span_counts`` (s,) int32 > 0 or None: the pixels of each span of the span passes, in
    order from b_0 (with ``span_bounds``): a span is a run of consecutive pixels of one row
    and one triangle, which ``evaluate`` uses (``_span_runs``); None where the rasterizer
    did not record them (where ``span_bounds`` is None, or spans too many to pay).

    ``pixel_tri`` as the rasterizer hands it on: ``head_tri`` (h,) int64 the first h
    pixels' triangles (all P of them where ``span_tri`` is None), and ``span_tri`` (s,)
    int64 or None the triangle of each span of ``span_counts``, whose pixels follow: where
    the spans are few and long (frames evaluated run by run, which read the spans'
    triangles and not the pixels'), the per-pixel triangles are not written out unless
    asked for (at 2048^2 level 5, 3 M pixels, 24 MB of fresh memory and 4 passes).
    """

    width: int
    height: int
    pixels: np.ndarray
    head_tri: np.ndarray
    tri_face: np.ndarray
    tri_corners: np.ndarray
    tri_back: np.ndarray
    tri_persp: np.ndarray
    tri_iw: np.ndarray
    vertex_z: np.ndarray
    clip_rows: np.ndarray
    clip_screen: np.ndarray
    clip_depth: np.ndarray
    renderer: Renderer
    pixel_rows: np.ndarray | None = None
    span_bounds: np.ndarray | None = None
    span_counts: np.ndarray | None = None
    span_tri: np.ndarray | None = None

    @cached_property
    def pixel_tri(self) -> np.ndarray:
        """(P,) int64: each covered pixel's triangle (see above)."""
        if self.span_tri is None:
            return self.head_tri
        h = len(self.head_tri)
        out = self.renderer.empty(len(self.pixels), np.int64)
        out[:h] = self.head_tri
        spread(self.span_tri, self.span_counts, out[h:])
        return out

    @cached_property
    def tri_depth(self) -> np.ndarray:
        """(3, T) float64: the window-z planes (see above)."""
        z = self.vertex_z.take(self.tri_corners)
        depth = depth_plane(z, self.tri_screen)
        depth[:, self.clip_rows] = self.clip_depth
        return depth

    @cached_property
    def tri_screen(self) -> np.ndarray:
        """(3, 3, T) float64: corner k's screen-linear barycentric plane (see above)."""
        screen = self.tri_persp / self.tri_iw[:, None]
        screen[:, :, self.clip_rows] = self.clip_screen
        return screen

    def evaluate(
        self,
        planes: np.ndarray,
        denominator: np.ndarray | None = None,
        dtype=np.float64,
        big: bool | None = None,
    ) -> np.ndarray:
        """Planes (..., 3, T) (see the class docstring) at every covered pixel: (..., P) in
        ``dtype``, divided by the plane ``denominator`` (3, T) unless it is None.

        The coefficients are gathered per pixel one row at a time (1-D gathers are much
        faster than gathers of short rows), or q0 + c q1 from tables where the triangles
        are few and big (``_columns``), and the sums are taken in float64, in chunks of
        ``Tuning.pixel_chunk`` pixels (so the temporaries stay small; in a few threads when
        ``big``, by default when the pixels are at least ``Tuning.threaded_pixels``: NumPy
        releases the GIL; each pixel's value is the same bits either way). Up to
        ``_AT_ONCE`` pixels, every plane's coefficients come in one gather and each step is
        one call for all the planes (``_evaluate_at_once``). Where the pixels are few runs of
        one triangle and row (``_span_runs``; planes without a denominator only long runs:
        ``PLAIN_RUN_SHARE``), run by run instead (``_evaluate_by_spans``): the same bits.
        """
        planes = np.asarray(planes)
        lead = planes.shape[:-2]
        flat = planes.reshape(math.prod(lead), 3, planes.shape[-1])
        P = len(self.pixels)
        rd = self.renderer
        W = self.width
        if P <= _AT_ONCE:
            return self._evaluate_at_once(flat, denominator, dtype).reshape(*lead, P)
        big = P >= rd.tuning.threaded_pixels if big is None else big
        runs = self._run_count  # (without making the runs: checked first)
        share = RUN_SHARE if denominator is not None else PLAIN_RUN_SHARE
        if runs is not None and runs * share <= P and self._run_columns is not None:
            out = self._evaluate_by_spans(flat, denominator, dtype, big, self._run_columns)
            return out.reshape(*lead, P)
        columns = self._columns  # (None: q0 + c q1 per pixel)
        out = rd.empty((len(flat), P), dtype)
        tables, den_table = [None] * len(flat), None
        if columns is not None:
            at, tri, col = columns
            tables = [column_table(q, tri, col) for q in flat]
            if denominator is not None:
                den_table = column_table(denominator, tri, col)

        def run(sl: slice) -> None:
            t = self.pixel_tri[sl]
            p = self.pixels[sl]
            r, c = pixel_rows_columns(p, W, rd.empty)
            n = len(t)
            v, g = rd.empty(n), rd.empty(n)
            if columns is None:

                def plane(q, table, o):
                    return plane_at(q, t, c, r, o, g)

            else:  # each pixel's entry: its triangle's entry for column 0, plus its column
                entry = rd.empty(n, np.intp)
                at.take(t, out=g, mode="clip")
                np.add(g, c, out=entry, casting="unsafe")  # (exact: an integer)

                def plane(q, table, o):
                    return plane_from_table(table, entry, q[2], t, r, o, g)

            inv = None
            if denominator is not None:
                inv = plane(denominator, den_table, rd.empty(n))
                np.reciprocal(inv, out=inv)
            for i, q in enumerate(flat):
                plane(q, tables[i], v)
                if inv is None:
                    out[i, sl] = v
                else:  # the product in float64, rounded to dtype as it is stored
                    np.multiply(v, inv, out=out[i, sl])

        rd.map(run, rd.chunks(P, big), big)
        return out.reshape(*lead, P)

    @cached_property
    def _span_runs(self) -> tuple[np.ndarray, ...] | None:
        """The covered pixels as runs of consecutive pixels of one row and one triangle: the
        small boxes' pixels one by one, then the spans (``span_counts``): (offsets (S + 1,)
        int64 where each run starts in the pixel order, then P; counts (S,) intp their
        pixels; tri (S,) int64 their triangle; row (S,) float64 and column (S,) int64 their
        first pixel's), or None without ``span_counts`` or where the runs are more than 1 /
        ``RUN_SHARE`` of the pixels (then a run's work costs more than it saves)."""
        S = self._run_count
        if S is None or S * RUN_SHARE > len(self.pixels):
            return None
        h = int(self.span_bounds[0])
        # (pooled, as every array of the runs' or the entries' size here: a 2048 x 2048
        # frame's 60-240 k runs made fresh arrays fault their pages in, the heap trimmed)
        empty = self.renderer.empty
        offsets = empty(S + 1, np.int64)
        offsets[:h] = self.renderer.iota(h)
        offsets[h] = h
        np.cumsum(self.span_counts, out=offsets[h + 1 :])
        offsets[h + 1 :] += h
        counts = np.subtract(offsets[1:], offsets[:-1], out=empty(S, np.intp))
        start = offsets[:-1]
        first = self.pixels.take(start, out=empty(S, np.int64), mode="clip")
        row, column = pixel_rows_columns(first, self.width, empty)  # (exact, as floats)
        column = column.astype(np.int64)
        if self.span_tri is None:
            tri = self.pixel_tri.take(start, out=empty(S, np.int64), mode="clip")
        else:  # (the runs are the head's pixels and the spans: no per-pixel triangles)
            tri = empty(S, np.int64)
            tri[:h] = self.head_tri[:h]
            tri[h:] = self.span_tri
        return offsets, counts, tri, row, column

    @cached_property
    def _run_count(self) -> int | None:
        """The runs of ``_span_runs`` (S), or None without ``span_counts`` or where they do
        not add up to the pixels after span_bounds[0] (counts of other bounds: a replaced
        record's)."""
        if self.span_counts is None or self.span_bounds is None:
            return None
        h = int(self.span_bounds[0])
        if h + int(self.span_counts.sum()) != len(self.pixels):
            return None
        return h + len(self.span_counts)

    def _evaluate_by_spans(self, flat, denominator, dtype, big: bool, columns) -> np.ndarray:
        """``evaluate`` of planes (k, 3, T) from column tables (``_columns``) where the pixels
        are few runs (``_span_runs``): (k, P) in ``dtype``, the same bits.

        A run's pixels read consecutive entries of its triangle's tables and share their row,
        so each pixel's entry is its run's first plus its place in the run (a repeat and an
        addition, not its row and column from its index: 5 passes), and the term r q2 of
        every plane is taken once per run and repeated to its pixels (not a gather and a
        product per pixel). The planes' tables (and the denominator's) are the columns of
        one (E, k + 1) table, so one gather of (k + 1)-wide rows reads them all and one
        addition adds the repeated row terms of all planes: about 9 passes per pixel in
        all for three colours over a denominator instead of 27 (L0 Gouraud 512^2, 146 k
        pixels, evaluation CPU min/median 2.08-2.30 / 2.24-2.68 ms -> 1.17-1.27 / 1.27-1.34,
        alternated in one process, load ~2)."""
        offsets, counts, tri_of, row_of, column_of = self._span_runs
        at, tri, col = columns
        rd, P, k = self.renderer, len(self.pixels), len(flat)
        every = flat if denominator is None else (*flat, denominator)
        m, E, S = len(every), len(tri), len(tri_of)
        # the tables as rows of m: column i plane i's q0 + c q1 (``column_table``), the
        # row terms r q2 (pooled, as the runs)
        table, row_terms = rd.empty((E, m)), rd.empty((S, m))
        scratch = rd.empty(max(E, S))
        for i, q in enumerate(every):
            column_table(q, tri, col, out=table[:, i], scratch=scratch[:E])
            part = q[2].take(tri_of, out=scratch[:S], mode="clip")
            np.multiply(part, row_of, out=row_terms[:, i])
        # each run's first entry, less its first pixel's place (exact integers)
        base = at.take(tri_of, out=scratch[:S], mode="clip").astype(np.int64)
        base += column_of
        base -= offsets[:-1]
        del scratch
        item = np.dtype((np.void, 8 * m))
        entries = table.view(item).reshape(E)
        out = rd.empty((k, P), dtype)

        def run(runs: tuple[int, int]) -> None:
            a, b = runs
            p0, p1 = int(offsets[a]), int(offsets[b])
            n = p1 - p0
            entry = np.repeat(base[a:b], counts[a:b])
            entry += p0
            entry += rd.iota(n)
            v = rd.empty((n, m))
            entries.take(entry, out=v.view(item).reshape(n), mode="clip")
            v += np.repeat(row_terms[a:b], counts[a:b], axis=0)
            if denominator is None:
                np.copyto(out[:, p0:p1], v.T)
            else:  # the product in float64, rounded to dtype as it is stored
                inv = np.reciprocal(v[:, k], out=rd.empty(n))
                np.multiply(v[:, :k].T, inv, out=out[:, p0:p1])

        # the chunks' bounds moved to the runs' starts (a run is evaluated whole)
        cuts = offsets.searchsorted([sl.start for sl in rd.chunks(P, big)]).tolist()
        cuts = sorted({*cuts, len(tri_of)})
        rd.map(run, list(zip(cuts[:-1], cuts[1:], strict=True)), big)
        return out

    @cached_property
    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Where ``evaluate`` reads q0 + c q1 from tables (``planes.column_table``) instead
        of computing it per pixel: a triangle's covered pixels lie in a few columns
        (``_column_ranges``), so its entries there serve all its pixels. (at (T,) float64
        each triangle's entry for column 0, which may lie outside the table: only its own
        columns are read; tri (E,) int64 and col (E,) float64 each entry's triangle and
        column), or None where the tables would hold more than 1 / ``_TABLE_SHARE`` as
        many entries as there are covered pixels or more than ``_TABLE_ENTRIES``.

        A pixel then costs one gather and an addition (its entry, shared by all planes)
        and per plane two gathers and two operations instead of three gathers and four:
        the Gouraud evaluation of a 512 x 512 frame of 20 faces took 2.33-2.40 ms instead
        of 2.76-2.91, of 1280 faces 3.40 instead of 3.89 (CPU minima)."""
        if len(self.tri_face) > _TABLE_ENTRIES // 8:
            return None  # (their ranges alone took 0.2 ms at 7 k triangles: seldom worth it)
        return self._column_layout(_TABLE_ENTRIES)

    @cached_property
    def _run_columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The column tables (as ``_columns``) that ``_evaluate_by_spans`` reads where the
        pixels are few runs (``_span_runs``), or None. A run's pixels read consecutive
        entries, so a table is read in order whatever its size: bounded only by 1 /
        ``_TABLE_SHARE`` of the pixels (a 2048 x 2048 frame's 60-275 k entries too)."""
        if self._span_runs is None or len(self.tri_face) * 32 > len(self.pixels):
            return None  # (the ranges of many triangles cost more than a few pixels save)
        return self._column_layout(len(self.pixels))

    def _column_layout(self, most: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``_columns``' tables (``_column_tables``), or None where they would hold more than
        1 / ``_TABLE_SHARE`` as many entries as there are covered pixels or more than
        ``most``."""
        E = int(self._column_widths.sum())
        if E * _TABLE_SHARE > len(self.pixels) or E > most:
            return None
        return self._column_tables

    @cached_property
    def _column_widths(self) -> np.ndarray:
        """(T,) int64 how many columns each triangle's ``_column_ranges`` span."""
        lo, hi = self._column_ranges
        return hi - lo + 1

    @cached_property
    def _column_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tables of ``_columns`` (at, tri, col) over every triangle's
        ``_column_ranges``, made once for ``_columns`` and ``_run_columns`` alike."""
        lo, widths = self._column_ranges[0], self._column_widths
        E = int(widths.sum())
        first = np.cumsum(widths) - widths  # each triangle's first entry
        at = first - lo
        # each entry's triangle: ones where the triangles start, summed (in pooled memory,
        # as its column: fresh arrays of a big frame's entries faulted their pages in)
        empty = self.renderer.empty
        tri = empty(E, np.intp)
        tri.fill(0)
        tri[first[1:]] = 1
        np.cumsum(tri, out=tri)
        col = np.subtract(  # lo, lo + 1, ... hi of each triangle (exact integers)
            self.renderer.iota(E), at.take(tri, out=empty(E, np.int64), mode="clip"), out=empty(E)
        )
        return at.astype(np.float64), tri, col

    @cached_property
    def _column_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (T,) int64: columns 0 <= lo <= hi < width between which each triangle's
        covered pixels lie. Its corners' columns, each where the other two corners' lines
        tri_persp[k] = 0 cross (as b_k = 0: the weights 1 / w are positive), with a column
        to spare for their rounding; every column for the triangles out of clipping (their
        planes are the original face's, whose corners may lie behind the eye) and where
        the crossing is not finite."""
        q = self.tri_persp  # (corner, coefficient, T)
        a, b = q.take([1, 2, 0], axis=0), q.take([2, 0, 1], axis=0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            det = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
            col = (a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]) / det  # (3, T) the corners' c
            lo = np.floor(col.min(axis=0)) - 1.0
            hi = np.ceil(col.max(axis=0)) + 1.0
        W = self.width
        bad = ~(np.isfinite(lo) & np.isfinite(hi))
        bad[self.clip_rows] = True
        lo[bad], hi[bad] = 0.0, W - 1.0
        lo = np.clip(lo, 0.0, W - 1.0).astype(np.int64)
        hi = np.clip(hi, 0.0, W - 1.0).astype(np.int64)
        return lo, np.maximum(lo, hi)

    def _evaluate_at_once(self, flat, denominator, dtype) -> np.ndarray:
        """``evaluate`` of planes (k, 3, T) at a few pixels: (k, P) in ``dtype``. The same
        operations in the same order as ``plane_at`` plane by plane (q0 + c q1, then + r
        q2, then times 1 / the denominator), each for all planes at once: a 1 x 1 frame's
        three colours took 9 calls instead of 35."""
        t = self.pixel_tri
        r, c = pixel_rows_columns(self.pixels, self.width, np.empty)
        q = flat.take(t, axis=2)  # (k, 3, P)
        v = np.multiply(q[:, 1], c)
        v += q[:, 0]
        g = np.multiply(q[:, 2], r)
        v += g
        if denominator is None:
            return v.astype(dtype, copy=False)
        inv, scratch = np.empty((2, len(t)))
        plane_at(denominator, t, c, r, inv, scratch)
        np.reciprocal(inv, out=inv)
        return np.multiply(v, inv, out=np.empty(v.shape, dtype))

    def reordered(self, order: np.ndarray) -> Fragments:
        """The same fragments with the covered pixels in the order ``order`` (P,), a
        permutation of them (every per-pixel result is computed pixel by pixel, so each
        pixel's is the same bit for bit in any order)."""
        return replace(
            self,
            pixels=self.pixels.take(order),
            head_tri=self.pixel_tri.take(order),
            pixel_rows=None,
            span_bounds=None,
            span_counts=None,
            span_tri=None,
        )

    def key_runs(self, tri_key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The covered pixels, in their order, as runs of one key, each pixel of key
        ``tri_key[pixel_tri[j]]`` (``tri_key`` (T,) int, one per triangle): (counts (r,)
        int64 > 0, keys (r,)) (two runs in a row may have one key).

        The rasterizer lists a pass's pixels in order of triangle, so ``pixel_tri`` rises
        in a few stretches (its span passes, ``span_bounds``, and those found among the
        pixels before them); in one, the pixels of a run of triangles of one key are one
        range, found by a binary search: one pass over the pixels that precede the span
        passes (finding the stretches) rather than a gather of each pixel's key and a pass
        over them. Where the stretches times the triangles' runs are many (another order),
        the pixels' keys are gathered."""
        pixel_tri = self.pixel_tri
        P = len(pixel_tri)
        if P == 0:
            return np.zeros(0, np.int64), np.zeros(0, tri_key.dtype)
        tri_start = np.flatnonzero(np.concatenate(([True], tri_key[1:] != tri_key[:-1])))
        # the span passes' stretches as the rasterizer says (``span_bounds``): the stretches
        # found only among the small boxes' pixels before them (a 512^2 frame of 16
        # spheres: 36 of 185 k pixels; every comparison is a pass over them)
        spans = np.array([P]) if self.span_bounds is None else self.span_bounds
        h = int(spans[0])  # the pixels before the span passes (all, without span_bounds)
        R = len(tri_start)
        if self.span_bounds is not None and 0 < h <= GATHERED_HEAD:
            parts = [
                _gathered_runs(pixel_tri[:h], tri_key),
                _searched_runs(pixel_tri, tri_key, tri_start, spans),
            ]
        else:
            n = max(h - 1, 0)  # comparisons of neighbours before the spans
            # (in pooled memory: a fresh array of them faulted its pages)
            down = np.less(pixel_tri[1 : n + 1], pixel_tri[:n], out=self.renderer.empty(n, bool))
            bounds = np.concatenate(([0], np.flatnonzero(down) + 1, spans))
            if (len(bounds) - 1) * R <= P // 8:
                parts = [_searched_runs(pixel_tri, tri_key, tri_start, bounds)]
            else:
                parts = [_gathered_runs(pixel_tri, tri_key)]
        # where the runs start, then P: the counts by one subtraction
        edges = np.concatenate([*(start for start, _ in parts), [P]])
        keys = np.concatenate([keys for _, keys in parts])
        counts = edges[1:] - edges[:-1]
        some = counts > 0
        return counts[some], keys[some]

    @cached_property
    def persp_denominator(self) -> np.ndarray:
        """(3, T): the plane sum_k tri_persp[k] (positive over each triangle)."""
        return self.tri_persp.sum(axis=0)

    @cached_property
    def pixel_face(self) -> np.ndarray:
        return self.tri_face.take(self.pixel_tri)

    @cached_property
    def pixel_front(self) -> np.ndarray:
        return ~self.tri_back.take(self.pixel_tri)

    @cached_property
    def pixel_bary(self) -> np.ndarray:
        return self.evaluate(self.tri_persp, self.persp_denominator, np.float32)

    @cached_property
    def pixel_bary_screen(self) -> np.ndarray:
        return self.evaluate(self.tri_screen, dtype=np.float32)

    @cached_property
    def pixel_depth(self) -> np.ndarray:
        d = self.evaluate(self.tri_depth)
        return np.clip(d, 0.0, 1.0, out=d).astype(np.float32)

    def _image(self, values: np.ndarray, empty, dtype) -> np.ndarray:
        tail = values.shape[1:]
        out = np.full((self.height * self.width, *tail), empty, dtype=dtype)
        out[self.pixels] = values
        return out.reshape(self.height, self.width, *tail)

    @cached_property
    def face_id(self) -> np.ndarray:
        return self._image(self.pixel_face, -1, np.int64)

    @cached_property
    def bary(self) -> np.ndarray:
        return self._image(self.pixel_bary.T, 0.0, np.float32)

    @cached_property
    def bary_screen(self) -> np.ndarray:
        return self._image(self.pixel_bary_screen.T, 0.0, np.float32)

    @cached_property
    def depth(self) -> np.ndarray:
        return self._image(self.pixel_depth, 1.0, np.float32)

    @cached_property
    def front_facing(self) -> np.ndarray:
        return self._image(self.pixel_front, False, bool)

    @property
    def mask(self) -> np.ndarray:
        return self._image(np.ones(len(self.pixels), dtype=bool), False, bool)


def _searched_runs(pixel_tri, tri_key, tri_start, bounds):
    """(start, keys) of the runs of one key (``Fragments.key_runs``) of the pixels
    ``bounds[0]`` .. ``bounds[-1]``, in whose stretches ``bounds`` (s + 1,) ``pixel_tri``
    rises, by a binary search in each for where the triangles' runs start (``tri_start``
    (R,)): start (s R,) the first pixel of each run (some runs empty) and keys (s R,)."""
    b = bounds.tolist()
    if len(b) < 2:  # (no stretch: every pixel before the span passes)
        return np.zeros(0, np.int64), np.zeros(0, tri_key.dtype)
    # (the method, not np.searchsorted: its dispatch cost 1.6 of a search's 2.4 us;
    # 21 stretches 90 -> 20 us)
    start = np.concatenate(
        [pixel_tri[x:y].searchsorted(tri_start) for x, y in zip(b[:-1], b[1:], strict=True)]
    )
    start += np.repeat(bounds[:-1], len(tri_start))
    # (one concatenation: np.tile's own code took 10 us)
    return start, np.concatenate([tri_key.take(tri_start)] * (len(b) - 1))


def _gathered_runs(pixel_tri, tri_key):
    """(start, keys) of the runs of one key of pixels of triangles ``pixel_tri`` (k,) in any
    order, by a gather of each pixel's key."""
    pixel_key = np.take(tri_key, pixel_tri)
    start = np.flatnonzero(np.concatenate(([True], pixel_key[1:] != pixel_key[:-1])))
    return start, np.take(pixel_key, start)


def spread(
    values: np.ndarray, counts: np.ndarray, out, offset: int = 0, steps=False, at=None
) -> None:
    """Runs of values (s,) int, counts (s,) int > 0 items each, written into ``out``
    (sum counts,) int64 in place: each run's value plus ``offset`` (``np.repeat``), or with
    ``steps`` value, value + 1, ... (a span's pixels from its first). As running sums of the
    steps (a jump at each run's start), so no temporary of the output's size is made. at:
    where each run starts in out (``run_starts(counts)``), if the caller has it already."""
    if len(values) == 0:
        return
    if at is None:
        at = run_starts(counts)
    out.fill(1 if steps else 0)
    jump = np.empty(len(values), np.int64)
    jump[0] = values[0] + offset
    np.subtract(values[1:], values[:-1], out=jump[1:])
    if steps:  # (from the previous run's last item)
        jump[1:] -= counts[:-1]
        jump[1:] += 1
    out[at] = jump
    out.cumsum(out=out)


def run_starts(counts: np.ndarray) -> np.ndarray:
    """(s,) int64: where each of runs of counts (s,) items starts, from 0."""
    at = counts.cumsum(dtype=np.int64)
    at -= counts
    return at
