"""Planes in the pixel coordinates: how the rasterizer hands per-triangle quantities on.

A plane q of T triangles is an array (3, T) standing for q[0] + c q[1] + r q[2] at the
centre of the pixel in column c and row r (the centre's offset of half a pixel is folded
into q[0]). Anything linear over a triangle in window space (screen-linear barycentrics,
window depth, screen-linear colours) is one plane per triangle; perspective-correct
quantities are a plane divided by another (``Fragments.evaluate``). Planes of several
channels stack in front: (..., 3, T).

Window x, y are fixed point (``SUBPIXEL_BITS`` fractional bits, integers held in float64),
so the edge functions below are exact (integers below 2^53): see ``raster.py``. The depth
test compares window depth quantised to ``DEPTH_BITS`` bits.
"""

from __future__ import annotations

import numpy as np

SUBPIXEL_BITS = 8
ONE = 1 << SUBPIXEL_BITS  # one pixel in fixed point
HALF = ONE >> 1  # the pixel centre's offset in fixed point
DEPTH_BITS = 30  # window depth in [0, 1] is compared quantised to this many bits (GL_LESS)


def screen_planes(X, Y, A, out=None, empty=np.empty) -> np.ndarray:
    """(3 corners, 3, t) screen-linear barycentric planes of counter-clockwise triangles:
    b_k = E_k / A with the exact edge function
    E_k(c, r) = dy_k (256 c + 128 - X_a) - dx_k (256 r + 128 - Y_a) of edge k (from corner
    a = k + 1 to k + 2). X, Y: three (t,) rows each of fixed-point corners; A (t,) > 0 twice
    the fixed-point area; out: a (3, 3, t) array to fill; empty: where the temporaries
    (and the planes without ``out``) come from (e.g. ``Renderer.empty``).

    Up to ``_PLANES_AT_ONCE`` triangles each step is taken for the three edges at once (on
    (3, t) arrays of the edges' corners: the same operations on each element, 16 calls
    instead of 31)."""
    t = len(A)
    inv_a = np.divide(1.0, A, out=empty(t))
    # (dy / A) 256 is dy (256 / A) exactly: scaling by 2^8 is exact
    step = np.multiply(inv_a, ONE, out=empty(t))
    neg_step = np.multiply(inv_a, -ONE, out=empty(t))
    planes = empty((3, 3, t)) if out is None else out
    if t <= _PLANES_AT_ONCE:
        X, Y = np.asarray(X), np.asarray(Y)  # (3, t)
        Xa, Ya = X.take(_FROM, axis=0), Y.take(_FROM, axis=0)  # edge k from corner k + 1
        dx = np.subtract(X.take(_TO, axis=0), Xa)  # to corner k + 2
        dy = np.subtract(Y.take(_TO, axis=0), Ya)
        q0, q1, q2 = planes[:, 0], planes[:, 1], planes[:, 2]
        np.subtract(HALF, Xa, out=q0)
        q0 *= dy
        np.subtract(HALF, Ya, out=q1)
        q1 *= dx
        q0 -= q1
        q0 *= inv_a
        np.multiply(dy, step, out=q1)
        np.multiply(dx, neg_step, out=q2)
        return planes
    dx, dy = empty(t), empty(t)
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        np.subtract(X[b], X[a], out=dx)
        np.subtract(Y[b], Y[a], out=dy)
        q = planes[k]
        np.subtract(HALF, X[a], out=q[0])
        q[0] *= dy
        np.subtract(HALF, Y[a], out=q[1])
        q[1] *= dx
        q[0] -= q[1]
        q[0] *= inv_a
        np.multiply(dy, step, out=q[1])
        np.multiply(dx, neg_step, out=q[2])
    return planes


_PLANES_AT_ONCE = 256  # triangles up to which screen_planes takes the three edges at once
_FROM, _TO = (
    np.array([1, 2, 0]),
    np.array([2, 0, 1]),
)  # each edge's corners (edge k: k + 1 -> k + 2)


def pixel_rows_columns(pixels, width: int, empty) -> tuple[np.ndarray, np.ndarray]:
    """Row r and column c (float64, both (P,)) of flat pixel indices ``pixels`` (P,) of an
    image ``width`` wide, from ``empty`` (``Renderer.empty``). In float64, exactly (faster
    than an integer divmod): (p + 0.5) / width lies at least 0.5 / width from an integer,
    so its floor is the row. A width that is a power of two takes a shift and a mask
    instead, the same values (2 passes instead of 5: 65 k pixels 113 -> 75 us)."""
    r, c = empty(len(pixels)), empty(len(pixels))
    shift = int(width).bit_length() - 1
    if width == 1 << shift and pixels.dtype.kind == "i":  # (exact below 2^53, as floats)
        np.right_shift(pixels, shift, out=r)
        np.bitwise_and(pixels, width - 1, out=c)
        return r, c
    np.add(pixels, 0.5, out=r)
    r *= 1.0 / width
    np.floor(r, out=r)
    np.multiply(r, width, out=c)
    np.subtract(pixels, c, out=c)
    return r, c


def plane_at(q, rows, c, r, out, scratch) -> np.ndarray:
    """The planes q (3, T) of triangles ``rows`` (P,) (valid rows of q) at columns c and rows
    r (P,): q0 + c q1 + r q2 into ``out`` (P,), in that order (every caller gets the same
    bits); ``scratch`` (P,) float64 is overwritten. Mode "clip" gathers unbuffered."""
    q[0].take(rows, out=out, mode="clip")
    for coef, x in ((q[1], c), (q[2], r)):
        coef.take(rows, out=scratch, mode="clip")
        np.multiply(scratch, x, out=scratch)
        np.add(out, scratch, out=out)
    return out


def column_table(q, tri, col, out=None, scratch=None) -> np.ndarray:
    """The part q0 + c q1 of planes q (3, T) tabulated: (E,) float64, entry e for triangle
    ``tri[e]`` (E,) at column ``col[e]`` (E,) float64; the same operations as ``plane_at``'s
    first two steps, so ``plane_from_table`` gives its bits. out, scratch: (E,) float64
    arrays to write it into and to gather in (each a fresh one if None)."""
    out = np.multiply(q[1].take(tri, out=scratch, mode="clip"), col, out=out)
    return np.add(q[0].take(tri, out=scratch, mode="clip"), out, out=out)


def plane_from_table(table, at, q2, rows, r, out, scratch) -> np.ndarray:
    """``plane_at`` with q0 + c q1 read from its ``column_table`` at the entries ``at`` (P,)
    intp (each pixel's triangle and column), then + r q2 (q2 (T,) the planes' third row;
    rows, r, out, scratch as for ``plane_at``): the same bits."""
    table.take(at, out=out, mode="clip")
    q2.take(rows, out=scratch, mode="clip")
    np.multiply(scratch, r, out=scratch)
    np.add(out, scratch, out=out)
    return out


def depth_plane(Z, screen, out=None) -> np.ndarray:
    """(3, t) window-z plane: z_0 + (z_1 - z_0) b_1 + (z_2 - z_0) b_2 (exactly z_0 where the
    corners' depths are equal, so equal-depth triangles tie exactly). Z: three (t,) rows of
    the corners' window z; screen (3, 3, t) their screen planes; out: (3, t) to fill."""
    dz1, dz2 = Z[1] - Z[0], Z[2] - Z[0]
    plane = np.empty(screen.shape[1:]) if out is None else out
    for i in range(3):
        np.multiply(screen[1, i], dz1, out=plane[i])
        plane[i] += screen[2, i] * dz2
    plane[0] += Z[0]
    return plane


def corner_planes(
    planes: np.ndarray, table: np.ndarray, rows: np.ndarray, empty, rotation=None, run=None
) -> np.ndarray:
    """sum_k table[:, rows[k]] planes[k]: (c, 3, T) planes of a per-corner quantity.

    planes (3, 3, T) weight planes; table (c, n) channel-major (contiguous rows: 1-D gathers),
    or the transpose of a C-contiguous (n, c) array (a view: whole rows are gathered, no
    copy of the table is made); rows (3, T) int64 each triangle's corners as columns of the
    table (valid columns); empty: where the arrays come from (``Renderer.empty``).
    rotation: None, or R (3, 3) for a vector quantity (c = 3): the planes of R @ the vector
    instead (the sum's planes rotated: T of them, not the vectors at P pixels). run: None,
    or a function (work, items) -> [work(item), ...] (``Renderer.map`` of a big job: its
    threads), which then runs the blocks in ``_CORNER_PARTS`` parts.

    ``_CORNER_BLOCK`` triangles at a time: a block's temporaries stay in the cache through
    every step (a million-face frame's (3, T) arrays do not). Up to ``_CORNER_BROADCAST``
    triangles, all channels at once (``_corner_planes_at_once``). Each triangle's planes are
    the same operations whatever the blocks and parts."""
    T = planes.shape[-1]
    if T <= _CORNER_BROADCAST:
        return _corner_planes_at_once(planes, table, rows, empty, rotation)
    out = empty((len(table), 3, T))
    b = max(1, min(T, _CORNER_BLOCK))
    by_row = not table.flags.c_contiguous and table.T.flags.c_contiguous

    def part(starts: list[int]) -> None:
        tmp = empty((3, b))
        vec = None if rotation is None else empty((3, 3, b))
        # a block's corner values: whole rows (3 corners, b, c), or one column at a time (b,)
        picked = empty((3, b, len(table)) if by_row else b, table.dtype)
        # float32 values widened (exactly) before the products: a float64 by float32
        # multiply casts as it goes, 1.5x the time of widening the (b,) column first
        wide = None if by_row or table.dtype == np.float64 else empty(b)
        for s0 in starts:
            sl = slice(s0, min(s0 + b, T))
            n = sl.stop - s0
            tb = tmp[:, :n]
            sums = out[:, :, sl] if vec is None else vec[:, :, :n]
            if by_row:  # ("clip": the rows are valid; unbuffered)
                for k in range(3):
                    table.T.take(rows[k, sl], axis=0, out=picked[k, :n], mode="clip")
            for ch, col in enumerate(table):
                o = sums[ch]
                for k in range(3):
                    if by_row:
                        value = picked[k, :n, ch]
                    else:
                        value = col.take(rows[k, sl], out=picked[:n], mode="clip")
                        if wide is not None:
                            value = wide[:n]
                            np.copyto(value, picked[:n])
                    np.multiply(planes[k, :, sl], value, out=o if k == 0 else tb)
                    if k:
                        o += tb
            if vec is not None:
                _rotate(rotation, sums, out[:, :, sl], tb)

    starts = list(range(0, T, b))
    if run is None or len(starts) == 1:
        part(starts)
    else:  # (parts rather than blocks: each part's scratch is made once)
        n = min(len(starts), _CORNER_PARTS)
        run(part, [starts[i::n] for i in range(n)])
    return out


# parts of a threaded corner_planes: more than the threads, so that a thread the machine
# holds back leaves its share to the others (Renderer.map hands the parts out in turn)
_CORNER_PARTS = 4
_CORNER_BLOCK = 1 << 14  # triangles per block of corner_planes
# triangles up to which corner_planes does all channels at once: past that the broadcast
# products ran several times slower than channel by channel (4-16 k triangles, load ~7)
_CORNER_BROADCAST = 256


def _corner_planes_at_once(planes, table, rows, empty, rotation) -> np.ndarray:
    """``corner_planes`` of a few triangles: every channel's corner values in one gather
    (c, 3, T), widened to float64 (exactly), and each corner's products and sums for all
    channels in one call (the same products, summed in the same order, as channel by
    channel: 7 calls instead of 4 per channel and corner, 36 for three colours; 20
    triangles 17 us instead of 49, load ~2)."""
    c, T = len(table), planes.shape[-1]
    if not table.flags.c_contiguous and table.T.flags.c_contiguous:
        # whole rows of the (n, c) array: a take along axis 1 would copy the whole table
        values = table.T.take(rows, axis=0).transpose(2, 0, 1)  # (c, 3, T)
    else:
        values = table.take(rows, axis=1)
    values = values.astype(np.float64, copy=False)
    out = empty((c, 3, T))
    tmp = empty((c, 3, T))
    for k in range(3):
        np.multiply(planes[k], values[:, k, None], out=out if k == 0 else tmp)
        if k:
            out += tmp
    if rotation is not None:
        vec, out = out, empty((c, 3, T))
        _rotate(rotation, vec, out, tmp[0])
    return out


def _rotate(R: np.ndarray, planes: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> None:
    """out[i] = sum_j R[i, j] planes[j] (planes, out (3, 3, t); tmp (3, t) scratch), the
    terms added in order j = 0, 1, 2."""
    for i in range(3):
        np.multiply(planes[0], R[i, 0], out=out[i])
        for j in (1, 2):
            np.multiply(planes[j], R[i, j], out=tmp)
            out[i] += tmp
