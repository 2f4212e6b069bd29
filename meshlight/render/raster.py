"""Exact, watertight triangle rasterization to a ``Fragments`` record (one entry per pixel).

Window convention: see ``camera.py`` (image row 0 at the top, pixel (r, c) samples at
(c + 0.5, r + 0.5), depth = GL window z in [0, 1]).

How (the way GPUs and Mesa's llvmpipe do it):
- Window x, y are snapped to fixed point with ``SUBPIXEL_BITS`` = 8 fractional bits, and the
  three edge functions are evaluated exactly (integers below 2^53, held in float64, where
  NumPy's arithmetic is vectorised; int64 multiplication is not). A pixel centre exactly on an
  edge belongs to the triangle only when the edge is a top or left edge (the top-left fill
  rule, "top" = towards image row 0), applied as a bias of one unit. An edge shared by two
  triangles has exactly opposite edge functions and opposite top-left status in the two, so
  every pixel centre is covered exactly once: coverage is watertight by construction,
  sub-pixel triangles included.
- Front faces are counter-clockwise in GL's window (y up), as glFrontFace(GL_CCW).
- Triangles are binned by the size class of their pixel bounding box's height (1, 2, 3, 4,
  6, 8, 12, ...). A box of one pixel is tested directly; otherwise every row of the box gets
  its exact span of covered centres from the three edge functions (a centre is covered iff
  it lies in all three half-rows), for all triangles of a class at once by broadcasting, and
  only the covered pixels are enumerated. Triangles whose bounding box holds no pixel centre, back
  faces (when culled) and zero-area triangles are dropped before any per-pixel work.
- Depth: window z is interpolated linearly in window space (as GL) and resolved with GL_LESS
  through one packed int64 key per candidate, (depth quantised to 30 bits) << 32 | triangle
  rank, and a per-pixel minimum; triangles are ranked in face order, so at equal depth the
  lowest face index (the first one GL would draw) wins. Fragments with depth > 1 (beyond
  the far plane) are discarded.
- Only the winning pixels get barycentrics: screen-linear ones from the edge functions, and
  perspective-correct ones weighted by 1 / w_clip, both mapped back to the original face's
  corners when the triangle was clipped (``clip.py``).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import MeshlightError
from .clip import FRUSTUM, NEEDS_CLIP, clip_triangles, cutting_planes, guard_band, outcodes

SUBPIXEL_BITS = 8
_ONE = 1 << SUBPIXEL_BITS
_HALF = _ONE >> 1
_DEPTH_BITS = 30
_DEPTH_SCALE = float(1 << _DEPTH_BITS)
_RANK_MASK = (1 << 32) - 1
_EMPTY = np.iinfo(np.int64).max
_CHUNK = 1 << 19  # box pixels (rows x columns) per span pass, to bound temporary memory
# window coordinates stay within the guard band, at most 2^16 pixels from the image (clip.py),
# so fixed-point coordinates, their differences and edge functions are integers below 2^53
MAX_SIZE = 1 << 16
# NumPy releases the GIL in its loops: the span passes of big meshes run in a few threads
_THREADS = max(1, min(4, len(os.sched_getaffinity(0))))
# below these sizes thread start-up and contention cost more than they save
_THREADED_TRIANGLES = 100_000
_THREADED_PIXELS = 250_000


@dataclass(frozen=True, eq=False)
class Fragments:
    """What the rasterizer saw at the pixel centres of a ``height`` x ``width`` image.

    Stored per covered pixel (P of them, in ascending row-major order; all per-pixel
    results of interpolation and shading come in this order):
    - ``pixels`` (P,) int64 flat indices r * width + c;
    - ``pixel_face`` (P,) int64 the visible face (row of the mesh's faces);
    - ``pixel_bary`` (3, P) float32 perspective-correct barycentrics with respect to the
      original face's three corners (row k = corner k), even where the face was clipped;
    - ``pixel_bary_screen`` (3, P) float32 screen-linear (window-space) barycentrics;
    - ``pixel_depth`` (P,) float32 GL window z in [0, 1];
    - ``pixel_front`` (P,) bool counter-clockwise in GL's window.

    And as full images (built on first use): ``face_id`` (H, W) int64 (-1 where empty),
    ``bary`` and ``bary_screen`` (H, W, 3) float32 (0 where empty), ``depth`` (H, W) float32
    (1 where empty), ``front_facing`` (H, W) bool, ``mask`` (H, W) bool.
    """

    width: int
    height: int
    pixels: np.ndarray
    pixel_face: np.ndarray
    pixel_bary: np.ndarray
    pixel_bary_screen: np.ndarray
    pixel_depth: np.ndarray
    pixel_front: np.ndarray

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


def _snap(v: np.ndarray) -> np.ndarray:
    """Window coordinates in pixels -> fixed point (integers held in float64)."""
    return np.rint(v * _ONE)


def _size_class(extent: np.ndarray) -> np.ndarray:
    """The smallest of 1, 2, 3, 4, 6, 8, 12, 16, 24, ... (powers of two and 3/4 of them)
    >= extent (extent >= 1, float), as int32: boxes are padded by less than half."""
    p2 = np.ldexp(1.0, np.frexp(extent - 1.0)[1])  # the power of two >= extent
    return np.where((p2 >= 4.0) & (extent <= 0.75 * p2), 0.75 * p2, p2).astype(np.int32)


@dataclass
class _Corners:
    """Window-space corners: per "vertex" arrays and (3, t) vertex indices per triangle.

    Triangles that came out of clipping get vertices of their own, appended after the
    mesh's. ``face`` (t,) is each triangle's original face (ascending); ``clipped`` (c,)
    the triangles (ascending) that came out of clipping and ``clip_bary`` (c, 3, 3) their
    corners' barycentrics in the original face."""

    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    IW: np.ndarray
    tris: np.ndarray
    face: np.ndarray
    clipped: np.ndarray
    clip_bary: np.ndarray


def _window(clip4: np.ndarray, width: int, height: int):
    """Clip coordinates as 4 rows (x, y, z, w), w > 0 -> (X, Y fixed point, z window, 1/w)."""
    inv_w = 1.0 / clip4[3]
    x = (clip4[0] * inv_w + 1.0) * (0.5 * width)
    y = (1.0 - clip4[1] * inv_w) * (0.5 * height)
    z = (clip4[2] * inv_w + 1.0) * 0.5
    return _snap(x), _snap(y), z, inv_w


def _corners(clip: np.ndarray, faces: np.ndarray, width: int, height: int) -> _Corners:
    """Reject triangles outside the view volume, clip those crossing the near plane or the
    guard band, and snap all corners to fixed point. clip: (n, 4)."""
    g = guard_band(width, height)
    n = len(clip)
    rows = np.ascontiguousarray(clip.T)  # (4, n): x, y, z, w rows
    x, y, z, w = rows
    FT = np.ascontiguousarray(faces.T)
    empty = np.zeros(0, dtype=np.int64)
    gw = g * w
    if (z >= -w).all() and (z <= w).all() and (np.abs(x) <= gw).all() and (np.abs(y) <= gw).all():
        # nothing to cut; triangles off the sides are dropped by their empty pixel boxes
        X, Y, Z, IW = _window(rows, width, height)
        return _Corners(X, Y, Z, IW, FT, np.arange(len(faces)), empty, np.zeros((0, 3, 3)))
    oc = outcodes(clip, g)
    ok = (oc & NEEDS_CLIP) == 0
    # vertices that need clipping get harmless window coordinates; only cut triangles use them
    X, Y, Z, IW = _window(np.where(ok, rows, np.array([[0.0], [0.0], [0.0], [1.0]])), width, height)
    o0, o1, o2 = oc[FT]
    live = ((o0 & o1 & o2) & FRUSTUM) == 0
    cut = ((o0 | o1 | o2) & NEEDS_CLIP) != 0
    simple = np.flatnonzero(live & ~cut)
    to_clip = np.flatnonzero(live & cut)
    tris = FT[:, simple]
    if to_clip.size == 0:
        return _Corners(X, Y, Z, IW, tris, simple, empty, np.zeros((0, 3, 3)))

    new, parent, bary = clip_triangles(clip[faces[to_clip]], cutting_planes(g))
    cX, cY, cZ, cIW = _window(new.reshape(-1, 4).T, width, height)
    X, Y, Z, IW = (np.concatenate(p) for p in ((X, cX), (Y, cY), (Z, cZ), (IW, cIW)))
    new_tris = n + np.arange(3 * len(new)).reshape(-1, 3).T
    face = np.concatenate([simple, to_clip[parent]])
    order = np.argsort(face, kind="stable")
    rank_of = np.empty_like(order)
    rank_of[order] = np.arange(len(order))
    new_rank = rank_of[len(simple) :]
    return _Corners(
        X,
        Y,
        Z,
        IW,
        np.concatenate([tris, new_tris], axis=1)[:, order],
        face[order],
        np.sort(new_rank),
        bary[np.argsort(new_rank)],
    )


def rasterize(
    clip: np.ndarray,
    faces: np.ndarray,
    width: int,
    height: int,
    cull_backfaces: bool = True,
) -> Fragments:
    """Rasterize triangles given by clip coordinates (n, 4) float64 and faces (m, 3) int64.

    width, height: the image size in pixels (rasterize at the supersampled size to
    supersample). Back faces (clockwise in GL's window) are skipped when cull_backfaces.
    Returns the ``Fragments`` of the nearest (GL_LESS) triangle at every pixel centre.
    """
    clip = np.asarray(clip, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    W, H = int(width), int(height)
    if not (1 <= W <= MAX_SIZE and 1 <= H <= MAX_SIZE):
        raise MeshlightError(
            f"the rasterized image (size x samples) must be 1 to {MAX_SIZE} pixels a side, "
            f"got {W}x{H}"
        )
    if clip.ndim != 2 or clip.shape[1] != 4:
        raise MeshlightError(f"clip coordinates must have shape (n, 4), got {clip.shape}")
    if not np.isfinite(clip).all():
        raise MeshlightError("vertex positions contain NaN or infinite values")
    if faces.size and (faces.min() < 0 or faces.max() >= len(clip)):
        raise MeshlightError(f"face indices must lie in [0, {len(clip) - 1}]")

    cs = _corners(clip, faces, W, H)
    # contiguous ranges of triangles (in face order) run in a few threads (NumPy releases
    # the GIL), interleaved for balance; each thread resolves visibility into its own buffer
    # (np.minimum.at is not atomic), and the buffers' minimum is GL_LESS over all triangles
    t = cs.tris.shape[1]
    threads = _THREADS if t >= _THREADED_TRIANGLES else 1
    cuts = np.linspace(0, t, (2 * threads if threads > 1 else 1) + 1).astype(np.int64)
    ranges = list(zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True))
    keys = [np.full(H * W, _EMPTY, dtype=np.int64) for _ in range(threads)]

    def work(k):
        return [
            _raster_range(cs, lo, hi, cull_backfaces, keys[k], W, H)
            for lo, hi in ranges[k::threads]
        ]

    if threads == 1:
        done = work(0)
    else:
        with ThreadPoolExecutor(threads) as pool:
            per_thread = list(pool.map(work, range(threads)))
        done = [per_thread[i % threads][i // threads] for i in range(len(ranges))]
    key = keys[0]
    for other in keys[1:]:
        np.minimum(key, other, out=key)
    tri, coef, IW, back = (np.concatenate([d[i] for d in done], axis=-1) for i in range(4))
    return _fragments(key, tri, coef, IW, back, cs, W, H)


def _raster_range(cs: _Corners, lo: int, hi: int, cull_backfaces: bool, zbuf, W: int, H: int):
    """Cull and set up the triangles lo .. hi of ``cs`` and fold them into zbuf (H*W,).

    Returns (tri (k,) the kept triangles
    (ascending, indices into cs.tris: the ranks in the keys), coef (6, k) their barycentric
    planes (see ``_resolve``), IW (3, k) their corners' 1 / w, back (k,) bool: clockwise,
    drawn with corners 1 and 2 swapped).
    """
    T = cs.tris[:, lo:hi]
    X, Y = cs.X[T], cs.Y[T]
    # orientation: A > 0 <=> counter-clockwise in GL's window (y up) <=> front facing
    A = (Y[1] - Y[0]) * (X[2] - X[0]) - (X[1] - X[0]) * (Y[2] - Y[0])
    tri = np.flatnonzero(A > 0 if cull_backfaces else A != 0)
    T, A = np.take(T, tri, axis=1), A[tri]
    X, Y = cs.X[T], cs.Y[T]
    # pixel bounding box of the candidate centres, clamped to the image
    inv = 1.0 / _ONE
    cmin = np.maximum(np.ceil((np.minimum(np.minimum(X[0], X[1]), X[2]) - _HALF) * inv), 0.0)
    cmax = np.minimum(np.floor((np.maximum(np.maximum(X[0], X[1]), X[2]) - _HALF) * inv), W - 1)
    rmin = np.maximum(np.ceil((np.minimum(np.minimum(Y[0], Y[1]), Y[2]) - _HALF) * inv), 0.0)
    rmax = np.minimum(np.floor((np.maximum(np.maximum(Y[0], Y[1]), Y[2]) - _HALF) * inv), H - 1)
    sel = np.flatnonzero((cmin <= cmax) & (rmin <= rmax))
    tri, T, A = tri[sel] + lo, np.take(T, sel, axis=1), A[sel]
    box = (cmin[sel], cmax[sel], rmin[sel], rmax[sel])
    back = A < 0
    if back.any():  # make every kept triangle counter-clockwise: swap corners 1 and 2
        T = T.copy()
        T[1, back], T[2, back] = T[2, back], T[1, back].copy()
        A = np.abs(A)
    X, Y = cs.X[T], cs.Y[T]
    coef = _resolve(zbuf, X, Y, cs.Z[T], A, box, tri, W)
    return tri, coef, cs.IW[T], back


def _edges(X: np.ndarray, Y: np.ndarray):
    """Edge k runs from corner k+1 to corner k+2 (opposite corner k).

    Returns (Xa, Ya, dx, dy, bias), all (3, t): the start corner of each edge, the edge
    vector, and bias 1 for edges that are not top-left (a centre exactly on them is
    outside), else 0.
    """
    Xa = np.empty_like(X)
    Ya = np.empty_like(Y)
    dx = np.empty_like(X)
    dy = np.empty_like(Y)
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        Xa[k], Ya[k] = X[a], Y[a]
        np.subtract(X[b], X[a], out=dx[k])
        np.subtract(Y[b], Y[a], out=dy[k])
    # top-left edges of a counter-clockwise (GL window) triangle, in image coordinates
    top_left = (dy > 0) | ((dy == 0) & (dx < 0))
    return Xa, Ya, dx, dy, (~top_left).astype(np.float64)


def _resolve(zbuf, X, Y, Z, A, box, rank, W):
    """Fold counter-clockwise triangles with ranks ``rank`` (t,) (ascending = the order GL
    would draw them in) into zbuf (H*W,) int64, the per-pixel minimum packed key (``_EMPTY``
    where nothing is drawn). Returns coef (6, t): the screen-linear barycentrics b1, b2 of
    each triangle as affine functions b = b_0 + c b_c + r b_r of the pixel column c and row
    r, rows (b1_0, b1_c, b1_r, b2_0, b2_c, b2_r)."""
    if len(A) == 0:
        return np.zeros((6, 0))
    cmin, cmax, rmin, rmax = box
    cols = cmax - cmin + 1.0
    rows = rmax - rmin + 1.0
    # size class: the box height rounded up (see _size_class); 0 for one-pixel boxes
    cls = np.where((cols == 1.0) & (rows == 1.0), np.int32(0), _size_class(rows))
    order = np.argsort(cls, kind="stable")  # the triangles grouped by class
    X, Y, Z = (np.take(v, order, axis=1) for v in (X, Y, Z))
    A = A[order]
    cmin, cols, rmin, rows, cls = cmin[order], cols[order], rmin[order], rows[order], cls[order]

    Xa, Ya, dx, dy, bias = _edges(X, Y)
    # edge functions at the first candidate centre (cmin, rmin), exact (integers < 2^53):
    # E_k(c, r) = dy_k (256 c + 128 - X_a) - dx_k (256 r + 128 - Y_a)
    e0 = dy * (cmin * _ONE + _HALF - Xa) - dx * (rmin * _ONE + _HALF - Ya)
    step_c = dy * _ONE
    step_r = -dx * _ONE
    # depth plane in units of 2^-30: z = Z0 + b1 (Z1 - Z0) + b2 (Z2 - Z0), b_k = E_k / A
    s = _DEPTH_SCALE / A
    dz1 = (Z[1] - Z[0]) * s
    dz2 = (Z[2] - Z[0]) * s
    d0 = Z[0] * _DEPTH_SCALE + dz1 * e0[1] + dz2 * e0[2]
    dc = dz1 * step_c[1] + dz2 * step_c[2]
    dr = dz1 * step_r[1] + dz2 * step_r[2]
    inv_a = 1.0 / A
    coef = np.empty((6, len(A)))
    for i, k in enumerate((1, 2)):  # b_k = E_k / A, E_k exact at (0, 0) too
        coef[3 * i][order] = (e0[k] - cmin * step_c[k] - rmin * step_r[k]) * inv_a
        coef[3 * i + 1][order] = step_c[k] * inv_a
        coef[3 * i + 2][order] = step_r[k] * inv_a
    e0 -= bias
    # Span form of edge k in a box row: base + j sc >= 0 <=> j >= t (sc > 0) or j <= t
    # (sc < 0) for t = base / -sc, the division correctly rounded, so ceil / floor are exact
    # wherever |t| < 2^27 (beyond, the box clamps anyway). A horizontal edge (sc = 0) acts as a
    # lower bound with sc = 2^-40: t <= 0 (no bound) when base >= 0, t >= 2^40 (empty) else.
    sc = np.where(step_c == 0.0, 2.0**-40, step_c)
    neg_sc = -sc
    lo_off = np.where(sc > 0.0, 0.0, -np.inf)
    hi_off = np.where(sc < 0.0, 0.0, np.inf)
    far = bool((Z > 1.0 - 1e-6).any())  # a corner near or beyond the far plane
    tri = (e0, step_r, neg_sc, lo_off, hi_off, d0, dc, dr, cmin, cols, rmin, rows, rank[order], far)

    # the work: (box rows per pass or 0 for one-pixel boxes, first, end, first row, rows)
    work = []
    starts = np.flatnonzero(np.diff(cls)) + 1
    for s0, s1 in zip(np.r_[0, starts], np.r_[starts, len(cls)], strict=True):
        ph = int(cls[s0])
        if ph == 0:
            work.append((0, s0, s1, 0, 0))
            continue
        # chunks of about _CHUNK box pixels (rows x columns)
        cost = np.cumsum(cols[s0:s1] * ph)
        cuts = np.searchsorted(cost, np.arange(_CHUNK, cost[-1], _CHUNK), side="right")
        bounds = np.unique(np.r_[0, cuts, s1 - s0])
        for c0, c1 in zip(bounds[:-1] + s0, bounds[1:] + s0, strict=True):
            band = ph if c1 - c0 > 1 else max(1, int(_CHUNK // cols[c0]))
            for r0 in range(0, ph, band):
                work.append((ph, int(c0), int(c1), r0, min(band, ph - r0)))

    for ph, c0, c1, r0, nrows in work:
        if ph == 0:
            _single_pass(zbuf, slice(c0, c1), tri, W)
        else:
            _span_pass(zbuf, slice(c0, c1), r0, nrows, tri, W)
    return coef


def _fold(zbuf, pix, depth, rank, far: bool) -> None:
    """GL_LESS: fold candidates (pixel, depth in 2^-30 units (overwritten), rank) into zbuf.
    far: whether some may lie beyond the far plane (depth > 1), to be dropped (clipped)."""
    if far:
        near = depth <= _DEPTH_SCALE
        if not near.all():
            pix, depth, rank = pix[near], depth[near], rank[near]
    np.maximum(depth, 0.0, out=depth)
    key = depth.astype(np.int64)
    key <<= 32
    key |= rank
    np.minimum.at(zbuf, pix, key)


def _single_pass(zbuf, g: slice, tri, W) -> None:
    """Triangles g whose box holds one pixel centre: test it."""
    e0, d0, cmin, rmin, rank, far = tri[0], tri[5], tri[8], tri[10], tri[12], tri[13]
    hit = np.flatnonzero((e0[0, g] >= 0) & (e0[1, g] >= 0) & (e0[2, g] >= 0)) + g.start
    if hit.size:
        _fold(zbuf, (rmin[hit] * W + cmin[hit]).astype(np.int64), d0[hit], rank[hit], far)


def _span_pass(zbuf, g: slice, r0, ph, tri, W) -> None:
    """Rows r0 .. r0 + ph of the boxes of the triangles g: exact spans, then their pixels."""
    e0, step_r, neg_sc, lo_off, hi_off, d0, dc, dr, cmin, cols, rmin, rows, rank, far = tri
    ii = np.arange(r0, r0 + ph, dtype=np.float64)[None, :]
    lo = np.zeros((g.stop - g.start, ph))
    hi = np.where(ii < rows[g, None], cols[g, None] - 1.0, -1.0)
    for k in range(3):
        t = ii * step_r[k, g, None]
        t += e0[k, g, None]  # E_k at column 0 of each row
        t /= neg_sc[k, g, None]
        bound = np.ceil(t)
        bound += lo_off[k, g, None]
        np.maximum(lo, bound, out=lo)
        np.floor(t, out=t)
        t += hi_off[k, g, None]
        np.minimum(hi, t, out=hi)
    counts = np.maximum(hi - lo + 1.0, 0.0).astype(np.int64).ravel()
    row = np.flatnonzero(counts)
    if row.size == 0:
        return
    counts = counts[row]
    total = int(counts.sum())
    t_of = row // ph + g.start
    i_of = row % ph + r0
    lo = lo.ravel()[row]
    # pixel p of the output belongs to row q at column lo_q + (p - start_q)
    start = (np.cumsum(counts) - counts).astype(np.float64)
    dc_t = dc[t_of]
    first = (rmin[t_of] + i_of) * W + cmin[t_of] + lo - start
    seq = np.arange(total, dtype=np.float64)
    pix = (np.repeat(first, counts) + seq).astype(np.int64)
    depth = np.repeat(d0[t_of] + i_of * dr[t_of] + (lo - start) * dc_t, counts)
    seq *= np.repeat(dc_t, counts)
    depth += seq
    _fold(zbuf, pix, depth, np.repeat(rank[t_of], counts), far)


def _fragments(key, tri, coef, IW, back, cs: _Corners, W, H) -> Fragments:
    """Barycentrics, depth and facing at the winning pixels (in chunks, to bound memory).

    tri (k,): the kept triangles (indices into cs.tris, the ranks in the keys); coef (6, k),
    IW (3, k), back (k,) theirs (see ``_raster_range``)."""
    pixels = np.flatnonzero(key != _EMPTY)
    P = len(pixels)
    local = np.zeros(cs.tris.shape[1], dtype=np.int64)  # rank -> row of tri
    local[tri] = np.arange(len(tri))
    face = np.empty(P, dtype=np.int64)
    bary = np.empty((3, P), dtype=np.float32)
    bary_s = np.empty((3, P), dtype=np.float32)
    depth = np.empty(P, dtype=np.float32)
    front = np.empty(P, dtype=bool)

    def run(sl: slice) -> None:
        px = pixels[sl]
        k = key[px]
        orig = k & _RANK_MASK  # row among all (pre-cull) triangles
        rank = local[orig]
        depth[sl] = (k >> 32).astype(np.float64) * (1.0 / _DEPTH_SCALE)
        r_i = px // W
        c = (px - r_i * W).astype(np.float64)
        r = r_i.astype(np.float64)
        g = [np.take(v, rank) for v in coef]
        bs = np.empty((3, len(px)))
        bs[1] = g[0] + c * g[1] + r * g[2]
        bs[2] = g[3] + c * g[4] + r * g[5]
        bs[0] = 1.0 - bs[1] - bs[2]
        bp = np.empty_like(bs)
        for kk in range(3):
            bp[kk] = bs[kk] * np.take(IW[kk], rank)
        bp /= bp[0] + bp[1] + bp[2]
        # back to the original corner order and face
        swapped = back[rank]
        if swapped.any():
            for b in (bs, bp):
                b[1, swapped], b[2, swapped] = b[2, swapped], b[1, swapped].copy()
        if cs.clipped.size:
            pos = np.minimum(np.searchsorted(cs.clipped, orig), len(cs.clipped) - 1)
            is_c = np.flatnonzero(cs.clipped[pos] == orig)
            if is_c.size:
                M = cs.clip_bary[pos[is_c]]
                bs[:, is_c] = np.einsum("jp,pjk->kp", bs[:, is_c], M)
                bp[:, is_c] = np.einsum("jp,pjk->kp", bp[:, is_c], M)
        face[sl] = cs.face[orig]
        bary[:, sl] = bp
        bary_s[:, sl] = bs
        front[sl] = ~swapped

    # chunks bound the temporaries; big images use a few threads (NumPy releases the GIL)
    threads = _THREADS if P >= _THREADED_PIXELS else 1
    size = max(1, min(_CHUNK, -(-P // threads)))
    chunks = [slice(s0, min(s0 + size, P)) for s0 in range(0, P, size)]
    if threads > 1:
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(run, chunks))
    else:
        for sl in chunks:
            run(sl)
    return Fragments(
        width=W,
        height=H,
        pixels=pixels,
        pixel_face=face,
        pixel_bary=bary,
        pixel_bary_screen=bary_s,
        pixel_depth=depth,
        pixel_front=front,
    )
