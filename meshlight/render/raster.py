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
- Triangles less than ``_SMALL`` (4) pixels across (most of a fine mesh) are grouped by the
  shape of their pixel box and every centre of the box is tested, all of a group at once;
  with the corners taken relative to the box the edge functions are small integers, exact
  in float32. Bigger triangles are binned by the size class of their box's height (1, 2, 3,
  4, 6, 8, 12, ...) and every row of the box gets its exact span of covered centres from the
  three edge functions (a centre is covered iff it lies in all three half-rows), for all
  triangles of a class at once by broadcasting, and only the covered pixels are enumerated.
  Triangles whose bounding box holds no pixel centre, back faces (when culled) and zero-area
  triangles are dropped before any per-pixel work.
- Depth (GL_LESS): only pixels with more than one candidate need a test (on a closed mesh
  with culled back faces, none). There window z is interpolated linearly in window space (as
  GL), packed into one int64 key per candidate, (depth quantised to 30 bits) << 32 |
  triangle rank, and the per-pixel minimum wins; triangles are ranked in face order, so at
  equal depth the lowest face index (the first one GL would draw) wins. Fragments with depth
  > 1 (beyond the far plane) are discarded.
- Deferred: the result holds, per covered pixel, only its winning triangle, and per visible
  triangle its barycentrics as planes in the pixel coordinates (screen-linear ones from the
  exact edge functions, perspective-correct ones weighted by 1 / w_clip, both mapped back to
  the original face's corners when the triangle was clipped, ``clip.py``). Interpolation and
  shading turn per-corner values into per-triangle planes and evaluate them once per pixel.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..errors import MeshlightError
from .buffers import empty_buffer
from .clip import FRUSTUM, NEEDS_CLIP, clip_triangles, cutting_planes, guard_band, outcodes

SUBPIXEL_BITS = 8
_ONE = 1 << SUBPIXEL_BITS
_HALF = _ONE >> 1
_DEPTH_BITS = 30
_DEPTH_SCALE = float(1 << _DEPTH_BITS)
_EMPTY = np.iinfo(np.int64).max
_SMALL = 4  # triangles less than _SMALL pixels across get every centre of their box tested
_CHUNK = 1 << 16  # box pixels (rows x columns) per span pass, to bound temporary memory
# window coordinates stay within the guard band, at most 2^16 pixels from the image (clip.py),
# so fixed-point coordinates, their differences and edge functions are integers below 2^53
MAX_SIZE = 1 << 16
# NumPy releases the GIL in its loops: very big jobs run in a few threads. Measured on a
# shared, loaded 2-core machine, two threads were 5-15 % slower than one at 330 k triangles
# and 191 k pixels (thread start-up, contention, per-thread malloc arenas), so only jobs well
# beyond that use them
_THREADS = max(1, min(4, len(os.sched_getaffinity(0))))
_THREADED_TRIANGLES = 1_000_000
_THREADED_PIXELS = 1_000_000
_RANGE = 1 << 16  # triangles per range of set-up and scan work
_PIXEL_CHUNK = 1 << 16  # pixels per pass of per-pixel work, to bound its temporaries


@dataclass(frozen=True, eq=False)
class Fragments:
    """What the rasterizer saw at the pixel centres of a ``height`` x ``width`` image.

    Stored per covered pixel (P of them, in the rasterizer's order: grouped by triangle, the
    same for any number of threads; all per-pixel results of interpolation and shading come
    in this order):
    - ``pixels`` (P,) int64 flat indices r * width + c, each covered pixel once;
    - ``pixel_tri`` (P,) int64 the visible triangle: a row of the triangle tables below.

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
    """

    width: int
    height: int
    pixels: np.ndarray
    pixel_tri: np.ndarray
    tri_face: np.ndarray
    tri_corners: np.ndarray
    tri_back: np.ndarray
    tri_persp: np.ndarray
    tri_iw: np.ndarray
    vertex_z: np.ndarray
    clip_rows: np.ndarray
    clip_screen: np.ndarray
    clip_depth: np.ndarray

    @cached_property
    def tri_depth(self) -> np.ndarray:
        """(3, T) float64: the window-z planes (see above)."""
        z = np.take(self.vertex_z, self.tri_corners)
        depth = _depth_plane(z, self.tri_screen)
        depth[:, self.clip_rows] = self.clip_depth
        return depth

    @cached_property
    def tri_screen(self) -> np.ndarray:
        """(3, 3, T) float64: corner k's screen-linear barycentric plane (see above)."""
        screen = self.tri_persp / self.tri_iw[:, None]
        screen[:, :, self.clip_rows] = self.clip_screen
        return screen

    def evaluate(
        self, planes: np.ndarray, denominator: np.ndarray | None = None, dtype=np.float64
    ) -> np.ndarray:
        """Planes (..., 3, T) (see the class docstring) at every covered pixel: (..., P) in
        ``dtype``, divided by the plane ``denominator`` (3, T) unless it is None.

        The coefficients are gathered per pixel one row at a time (1-D gathers are much
        faster than gathers of short rows) and the sums are taken in float64, in chunks of
        pixels (so the temporaries stay small; big images in a few threads: NumPy releases
        the GIL).
        """
        planes = np.asarray(planes)
        lead = planes.shape[:-2]
        flat = planes.reshape(int(np.prod(lead)), 3, planes.shape[-1])
        P = len(self.pixels)
        out = empty_buffer((len(flat), P), dtype)
        W = self.width

        def run(sl: slice) -> None:
            t = self.pixel_tri[sl]
            p = self.pixels[sl]
            r, c, v, g = (empty_buffer(len(t)) for _ in range(4))
            np.add(p, 0.5, out=r)
            r *= 1.0 / W  # floor is exact: the fraction lies in [0.5 / W, 1 - 0.5 / W]
            np.floor(r, out=r)
            np.multiply(r, W, out=c)
            np.subtract(p, c, out=c)

            def plane(q, o):
                # mode "clip" (the rows are valid): an unbuffered gather into o
                np.take(q[0], t, out=o, mode="clip")
                for coef, x in ((q[1], c), (q[2], r)):
                    np.take(coef, t, out=g, mode="clip")
                    np.multiply(g, x, out=g)
                    np.add(o, g, out=o)

            inv = None
            if denominator is not None:
                inv = empty_buffer(len(t))
                plane(denominator, inv)
                np.reciprocal(inv, out=inv)
            for i, q in enumerate(flat):
                plane(q, v)
                if inv is not None:
                    v *= inv
                out[i, sl] = v

        _in_chunks(run, P)
        return out.reshape(*lead, P)

    @cached_property
    def persp_denominator(self) -> np.ndarray:
        """(3, T): the plane sum_k tri_persp[k] (positive over each triangle)."""
        return self.tri_persp.sum(axis=0)

    @cached_property
    def pixel_face(self) -> np.ndarray:
        return np.take(self.tri_face, self.pixel_tri)

    @cached_property
    def pixel_front(self) -> np.ndarray:
        return ~np.take(self.tri_back, self.pixel_tri)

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


def _in_chunks(run, n: int) -> None:
    """run(slice) over n items in chunks of _PIXEL_CHUNK, in threads when n is big."""
    chunks = [slice(s, min(s + _PIXEL_CHUNK, n)) for s in range(0, n, _PIXEL_CHUNK)]
    threads = _THREADS if n >= _THREADED_PIXELS else 1
    if threads > 1:
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(run, chunks))
    else:
        for sl in chunks:
            run(sl)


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
    mesh's. ``face`` (t,) is each triangle's original face (ascending; None: the identity);
    ``clipped`` (c,) the triangles (ascending) that came out of clipping and ``clip_bary``
    (c, 3, 3) their corners' barycentrics in the original face (clip-space linear), and
    ``clip_w`` (c, 3) the clip w of the original face's corners. ``XY`` (n, 2) holds the
    fixed-point X and Y side by side (one gather fetches both); X and Y are views of it."""

    XY: np.ndarray
    Z: np.ndarray
    IW: np.ndarray
    tris: np.ndarray
    face: np.ndarray | None
    clipped: np.ndarray
    clip_bary: np.ndarray
    clip_w: np.ndarray

    @property
    def X(self) -> np.ndarray:
        return self.XY[:, 0]

    @property
    def Y(self) -> np.ndarray:
        return self.XY[:, 1]


def _window(clip4: np.ndarray, width: int, height: int):
    """Clip coordinates as 4 rows (x, y, z, w), w > 0 -> (XY (n, 2) fixed point, z window,
    1/w)."""
    inv_w = 1.0 / clip4[3]
    xy = np.empty((len(inv_w), 2))
    x = (clip4[0] * inv_w + 1.0) * (0.5 * width)
    xy[:, 0] = _snap(x)
    y = (1.0 - clip4[1] * inv_w) * (0.5 * height)
    xy[:, 1] = _snap(y)
    z = (clip4[2] * inv_w + 1.0) * 0.5
    return xy, z, inv_w


def _corners(clip: np.ndarray, faces: np.ndarray, width: int, height: int) -> _Corners:
    """Reject triangles outside the view volume, clip those crossing the near plane or the
    guard band, and snap all corners to fixed point. clip: (n, 4)."""
    g = guard_band(width, height)
    n = len(clip)
    rows = np.ascontiguousarray(clip.T)  # (4, n): x, y, z, w rows
    x, y, z, w = rows
    FT = faces.T  # a view: gathers through it visit the faces in memory order
    empty = np.zeros(0, dtype=np.int64)
    gw = g * w
    if (z >= -w).all() and (z <= w).all() and (np.abs(x) <= gw).all() and (np.abs(y) <= gw).all():
        # nothing to cut; triangles off the sides are dropped by their empty pixel boxes
        XY, Z, IW = _window(rows, width, height)
        return _Corners(XY, Z, IW, FT, None, empty, np.zeros((0, 3, 3)), np.zeros((0, 3)))
    oc = outcodes(clip, g)
    ok = (oc & NEEDS_CLIP) == 0
    # vertices that need clipping get harmless window coordinates; only cut triangles use them
    XY, Z, IW = _window(np.where(ok, rows, np.array([[0.0], [0.0], [0.0], [1.0]])), width, height)
    o0, o1, o2 = oc[FT]
    live = ((o0 & o1 & o2) & FRUSTUM) == 0
    cut = ((o0 | o1 | o2) & NEEDS_CLIP) != 0
    simple = np.flatnonzero(live & ~cut)
    to_clip = np.flatnonzero(live & cut)
    tris = FT[:, simple]
    if to_clip.size == 0:
        return _Corners(XY, Z, IW, tris, simple, empty, np.zeros((0, 3, 3)), np.zeros((0, 3)))

    new, parent, bary = clip_triangles(clip[faces[to_clip]], cutting_planes(g))
    cXY, cZ, cIW = _window(new.reshape(-1, 4).T, width, height)
    XY, Z, IW = (np.concatenate(p) for p in ((XY, cXY), (Z, cZ), (IW, cIW)))
    new_tris = n + np.arange(3 * len(new)).reshape(-1, 3).T
    face = np.concatenate([simple, to_clip[parent]])
    order = np.argsort(face, kind="stable")
    rank_of = np.empty_like(order)
    rank_of[order] = np.arange(len(order))
    new_rank = rank_of[len(simple) :]
    by_rank = np.argsort(new_rank)
    return _Corners(
        XY,
        Z,
        IW,
        np.concatenate([tris, new_tris], axis=1)[:, order],
        face[order],
        np.sort(new_rank),
        bary[by_rank],
        w[faces[to_clip[parent[by_rank]]]],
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
    # (one pass: negative indices are huge as unsigned)
    if faces.size and faces.view(np.uint64).max() >= len(clip):
        raise MeshlightError(f"face indices must lie in [0, {len(clip) - 1}]")

    cs = _corners(clip, faces, W, H)
    # contiguous ranges of triangles (in face order; how many depends on the job only, so
    # the result does not depend on the threads; small enough for their temporaries to stay
    # in cache) run in a few threads when there are many (NumPy releases the GIL)
    t = cs.tris.shape[1]
    n_ranges = max(1, -(-t // _RANGE))
    cuts = np.linspace(0, t, n_ranges + 1).astype(np.int64).tolist()
    ranges = list(zip(cuts[:-1], cuts[1:], strict=True))
    threads = min(_THREADS, n_ranges) if t >= _THREADED_TRIANGLES else 1

    def work(r):
        return _raster_range(cs, r[0], r[1], cull_backfaces, W, H)

    if threads == 1:
        done = [work(r) for r in ranges]
    else:
        with ThreadPoolExecutor(threads) as pool:
            done = list(pool.map(work, ranges))
    # kept triangles of all ranges, ascending in face order (their index is the GL_LESS rank)
    tri, A, back = (np.concatenate([d[i] for d in done]) for i in range(3))
    # the candidates of all ranges, written once into their final arrays: first the pixel
    # pieces of all ranges, then the spans of all ranges
    offsets = np.cumsum([0] + [len(d[0]) for d in done]).tolist()
    pieces = [(f, off) for d, off in zip(done, offsets, strict=False) for f in d[3]]
    found = [(f, off) for f, off in pieces if f[2] is None]
    spans = [(f, off) for f, off in pieces if f[2] is not None]
    n_found = sum(len(f[0]) for f, _ in found)
    n = n_found + sum(f[3] for f, _ in spans)
    pix = empty_buffer(n, np.int64)
    own = empty_buffer(n, np.int64)
    at = 0
    for (p, o, _), offset in found:
        pix[at : at + len(p)] = p
        np.add(o, offset, out=own[at : at + len(p)])
        at += len(p)
    for (start, rows_own, counts, total), offset in spans:
        _expand_spans(start, rows_own, counts, pix[at : at + total], own[at : at + total], offset)
        at += total
    pix, own = _visibility(pix, own, cs, tri, A, back, W, H)
    return _fragments(pix, own, tri, A, back, cs, faces, W, H)


def _raster_range(cs: _Corners, lo: int, hi: int, cull_backfaces: bool, W: int, H: int):
    """Cull, set up and scan the triangles lo .. hi of ``cs``.

    Returns (tri (k,) the kept triangles (ascending, indices into cs.tris), A (k,) twice
    their fixed-point area (> 0), back (k,) bool: clockwise, scanned with corners 1 and 2
    swapped (see ``_ccw``), and the candidates as a list of pieces (see ``_scan``: pixels
    whose centre a triangle covers and that triangle as a row of tri, or spans of them)).
    """
    T = cs.tris[:, lo:hi]
    XY = np.take(cs.XY, T, axis=0, out=empty_buffer((*T.shape, 2)), mode="clip")  # (3, t, 2)
    X, Y = XY[..., 0], XY[..., 1]
    # orientation: A > 0 <=> counter-clockwise in GL's window (y up) <=> front facing
    A = (Y[1] - Y[0]) * (X[2] - X[0]) - (X[1] - X[0]) * (Y[2] - Y[0])
    tri = np.flatnonzero(A > 0 if cull_backfaces else A != 0)
    X, Y, A = (np.take(v, tri, axis=-1) for v in (X, Y, A))
    # pixel bounding box of the candidate centres, clamped to the image
    x0 = np.minimum(np.minimum(X[0], X[1]), X[2])
    x1 = np.maximum(np.maximum(X[0], X[1]), X[2])
    y0 = np.minimum(np.minimum(Y[0], Y[1]), Y[2])
    y1 = np.maximum(np.maximum(Y[0], Y[1]), Y[2])
    # small: less than _SMALL pixels across, so at most _SMALL x _SMALL centres in the box
    small = (x1 - x0 < _SMALL * _ONE) & (y1 - y0 < _SMALL * _ONE)
    inv = 1.0 / _ONE
    cmin = np.maximum(np.ceil((x0 - _HALF) * inv), 0.0)
    cmax = np.minimum(np.floor((x1 - _HALF) * inv), W - 1)
    rmin = np.maximum(np.ceil((y0 - _HALF) * inv), 0.0)
    rmax = np.minimum(np.floor((y1 - _HALF) * inv), H - 1)
    box = (cmin, cmax, rmin, rmax)
    ok = (cmin <= cmax) & (rmin <= rmax)  # else no pixel centre in the box: nothing to scan
    back = A < 0
    if back.any():  # make every kept triangle counter-clockwise: swap corners 1 and 2
        for v in (X, Y):
            v[1, back], v[2, back] = v[2, back], v[1, back].copy()
        A = np.abs(A)
    return tri + lo, A, back, _scan(X, Y, box, small, ok, W)


def _edges(X: np.ndarray, Y: np.ndarray, out=None):
    """Edge k runs from corner k+1 to corner k+2 (opposite corner k).

    Returns (Xa, Ya, dx, dy), all (3, t): the start corner of each edge and the edge vector
    (the rows of out (4, 3, t), if given).
    """
    if out is None:
        out = np.empty((4, *X.shape), dtype=X.dtype)
    Xa, Ya, dx, dy = out
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        Xa[k], Ya[k] = X[a], Y[a]
        np.subtract(X[b], X[a], out=dx[k])
        np.subtract(Y[b], Y[a], out=dy[k])
    return Xa, Ya, dx, dy


def _scan(X, Y, box, small, ok, W):
    """The pixel centres covered by counter-clockwise triangles (X, Y (3, t) fixed point,
    pixel boxes ``box``, ``small`` (t,) bool: less than _SMALL pixels across, ``ok`` (t,)
    bool: the box holds a centre), as pieces: (pix (q,) int64 pixels, own (q,) int64 the
    triangle of each, None) from small boxes, (start, own, counts, total) spans from bigger
    triangles (see ``_span_pass``)."""
    found = []
    sel = np.flatnonzero(small & ok)
    if sel.size:
        found += _small_boxes(sel, X, Y, box, W)
    sel = np.flatnonzero(~small & ok)
    if sel.size:
        found += _spans(sel, X, Y, box, W)
    return found


def _small_boxes(sel, X, Y, box, W):
    """Triangles sel, less than _SMALL pixels across: test every centre of their boxes.

    Grouped by box shape, all of a group's centres at once, with the corners relative to the
    box's first centre: coordinates and edge functions are then integers below 2^23, which
    float32 holds exactly. Returns [(pix, own, None), ...] per group."""
    cmin, cmax, rmin, rmax = (np.take(v, sel) for v in box)
    shape = ((cmax - cmin) * _SMALL + (rmax - rmin)).astype(np.int8)
    perm = np.argsort(shape, kind="stable")  # a radix sort
    order = sel[perm]
    bounds = np.cumsum(np.bincount(shape, minlength=_SMALL * _SMALL)).tolist()
    cmin, rmin = cmin[perm], rmin[perm]
    Xr = np.take(X, order, axis=1)
    Xr -= cmin * _ONE + _HALF
    Yr = np.take(Y, order, axis=1)
    Yr -= rmin * _ONE + _HALF
    Xa, Ya, dx, dy = _edges(Xr.astype(np.float32), Yr.astype(np.float32))
    # the edge functions at the first centre, the top-left bias, the steps along a row
    # (dy) and down a column (-dx)
    base = dx * Ya
    base -= dy * Xa
    base -= ~((dy > 0) | ((dy == 0) & (dx < 0)))
    dy *= _ONE
    dx *= -_ONE
    start = (rmin * W + cmin).astype(np.int64)
    out = []
    for g, (s0, s1) in enumerate(zip([0, *bounds[:-1]], bounds, strict=True)):
        if s0 == s1:
            continue
        jf, if_, offset = _box_centres(g, W)
        inside = e = tmp = None
        for k in range(3):  # (centres, triangles): the long axis last
            if e is None:
                e = jf * dy[k, s0:s1]
                tmp = if_ * dx[k, s0:s1]
            else:
                np.multiply(jf, dy[k, s0:s1], out=e)
                np.multiply(if_, dx[k, s0:s1], out=tmp)
            e += tmp
            e += base[k, s0:s1]
            inside = e >= 0.0 if inside is None else np.logical_and(inside, e >= 0.0, out=inside)
        pos, t = np.divmod(np.flatnonzero(inside), s1 - s0)
        t += s0
        pix = np.take(start, t)
        pix += np.take(offset, pos)
        out.append((pix, np.take(order, t), None))
    return out


@lru_cache(maxsize=64)
def _box_centres(shape: int, W: int):
    """The centres of a small box of shape code (columns - 1) * _SMALL + rows - 1, row by
    row: columns and rows (c, 1) float32 relative to the first, and their pixel offsets
    (c,) int64 in an image W wide (read-only, cached: the same few shapes every frame)."""
    nc, nr = shape // _SMALL + 1, shape % _SMALL + 1
    jj = np.tile(np.arange(nc), nr)
    ii = np.repeat(np.arange(nr), nc)
    out = jj.astype(np.float32)[:, None], ii.astype(np.float32)[:, None], jj + ii * W
    for a in out:
        a.flags.writeable = False
    return out


def _spans(sel, X, Y, box, W):
    """Triangles sel, bigger ones: every row of the box gets its exact span of covered
    centres, for all triangles of a size class (box height, see _size_class) at once.
    Returns [(start, own, counts, total), ...] per pass (see ``_span_pass``)."""
    # per-triangle set-up in two pooled blocks (it lives through all the passes)
    n = len(sel)
    per = empty_buffer((4, n))
    rmax = np.take(box[3], sel)
    rmin = np.take(box[2], sel)
    cls = _size_class(rmax - rmin + 1.0)
    perm = np.argsort(cls, kind="stable")  # the triangles grouped by class
    order, cls = sel[perm], cls[perm]
    cmin, cols, rows, first = per
    np.take(box[0], order, out=cmin)
    np.take(box[1], order, out=cols)
    cols -= cmin
    cols += 1.0
    np.take(box[3], order, out=rows)
    rmin = np.take(box[2], order)
    rows -= rmin
    rows += 1.0
    np.multiply(rmin, W, out=first)
    first += cmin  # the box's first pixel
    work = empty_buffer((4, 3, n))
    np.take(X, order, axis=1, out=work[2])
    np.take(Y, order, axis=1, out=work[3])
    edges = _edges(work[2].copy(), work[3].copy(), out=work)
    Xa, Ya, dx, dy = edges
    # top-left edges of a counter-clockwise (GL window) triangle, in image coordinates: a
    # centre exactly on any other edge is outside (a bias of one unit)
    bias = ~((dy > 0) | ((dy == 0) & (dx < 0)))
    # edge functions at the first candidate centre (cmin, rmin), exact (integers < 2^53):
    # E_k(c, r) = dy_k (256 c + 128 - X_a) - dx_k (256 r + 128 - Y_a)
    setup = empty_buffer((5, 3, n))
    e0, step_r, neg_sc, lo_off, hi_off = setup
    np.subtract(cmin * _ONE + _HALF, Xa, out=e0)
    e0 *= dy
    np.subtract(rmin * _ONE + _HALF, Ya, out=Xa)
    Xa *= dx
    e0 -= Xa
    e0 -= bias
    np.multiply(dx, -_ONE, out=step_r)
    # Span form of edge k in a box row: base + j sc >= 0 <=> j >= t (sc > 0) or j <= t
    # (sc < 0) for t = base / -sc (sc = 256 dy, the step along a row), the division correctly
    # rounded, so ceil / floor are exact wherever |t| < 2^27 (beyond, the box clamps anyway).
    # A horizontal edge (sc = 0) acts as a lower bound with sc = 2^-40: t <= 0 (no bound)
    # when base >= 0, t >= 2^40 (empty) else.
    sc = dy
    sc *= _ONE
    np.putmask(sc, sc == 0.0, 2.0**-40)
    np.negative(sc, out=neg_sc)
    lo_off.fill(0.0)
    np.putmask(lo_off, sc < 0.0, -np.inf)
    hi_off.fill(np.inf)
    np.putmask(hi_off, sc < 0.0, 0.0)
    tri = (e0, step_r, neg_sc, lo_off, hi_off, first, cols, rows, order)

    # the work: (box rows per pass, first, end, first row, rows), passes of about _CHUNK
    # box pixels (rows x columns)
    out = []
    starts = np.flatnonzero(np.diff(cls)) + 1
    for s0, s1 in zip(np.r_[0, starts], np.r_[starts, len(cls)], strict=True):
        ph = int(cls[s0])
        cost = np.cumsum(cols[s0:s1] * ph)
        cuts = np.searchsorted(cost, np.arange(_CHUNK, cost[-1], _CHUNK), side="right")
        bounds = np.unique(np.r_[0, cuts, s1 - s0])
        for c0, c1 in zip(bounds[:-1] + s0, bounds[1:] + s0, strict=True):
            band = ph if c1 - c0 > 1 else max(1, int(_CHUNK // cols[c0]))
            for r0 in range(0, ph, band):
                out.append(_span_pass(slice(int(c0), int(c1)), r0, min(band, ph - r0), tri, W))
    return out


def _expand_spans(start, own, counts, pix_out, own_out, offset: int = 0) -> None:
    """Spans (start (s,) int64 first pixel, own (s,) int32 triangle, counts (s,) int32 > 0
    pixels) -> their pixels start_q, start_q + 1, ... in pix_out (sum counts,) int64 and the
    triangle of each plus ``offset`` in own_out (int64), in place: running sums of the steps
    (1 within a span, a jump at each span's start), so no temporary of the pixels' size is
    made."""
    if len(start) == 0:
        return
    at = np.cumsum(counts, dtype=np.int64)
    at -= counts  # where each span starts in the output
    pix_out.fill(1)
    jump = np.empty_like(start)
    jump[0] = start[0]
    np.subtract(start[1:], start[:-1], out=jump[1:])
    jump[1:] -= counts[:-1]
    jump[1:] += 1
    pix_out[at] = jump
    np.cumsum(pix_out, out=pix_out)
    own_out.fill(0)
    jump[0] = own[0] + offset
    np.subtract(own[1:], own[:-1], out=jump[1:])
    own_out[at] = jump
    np.cumsum(own_out, out=own_out)


def _span_pass(g: slice, r0, ph, tri, W):
    """Rows r0 .. r0 + ph of the boxes of the triangles g: exact spans, as (start (s,) int64
    each span's first pixel, own (s,) int32 its triangle, from the ``own`` of ``tri``,
    counts (s,) int32 > 0 its pixels, their sum) (see ``_expand_spans``), triangle by
    triangle. The work arrays are (rows, triangles): the long axis last."""
    e0, step_r, neg_sc, lo_off, hi_off, first, cols, rows, own = tri
    ii = np.arange(r0, r0 + ph, dtype=np.float64)[:, None]
    lo = np.zeros((ph, g.stop - g.start))
    hi = np.where(ii < rows[g], cols[g] - 1.0, -1.0)
    t = np.empty_like(lo)
    bound = np.empty_like(lo)
    for k in range(3):
        np.multiply(ii, step_r[k, g], out=t)
        t += e0[k, g]  # E_k at column 0 of each row
        t /= neg_sc[k, g]
        np.ceil(t, out=bound)
        bound += lo_off[k, g]
        np.maximum(lo, bound, out=lo)
        np.floor(t, out=t)
        t += hi_off[k, g]
        np.minimum(hi, t, out=hi)
    hi -= lo
    hi += 1.0  # the covered centres of each row (<= 0: none)
    tl, i_of = np.nonzero(hi.T > 0.0)  # triangle by triangle
    counts = hi[i_of, tl].astype(np.int32)
    t_of = tl + g.start
    start = first[t_of] + lo[i_of, tl]
    start += (i_of + r0) * W
    return start.astype(np.int64), own[t_of].astype(np.int32), counts, int(counts.sum())


def _screen_planes(X, Y, A, out=None) -> np.ndarray:
    """(3 corners, 3, t) screen-linear barycentric planes (see ``Fragments``) of
    counter-clockwise triangles: b_k = E_k / A with the exact edge function
    E_k(c, r) = dy_k (256 c + 128 - X_a) - dx_k (256 r + 128 - Y_a) of edge k (from corner
    a = k + 1 to k + 2). X, Y: three (t,) rows each; out: a (3, 3, t) array to fill."""
    inv_a = 1.0 / A
    planes = np.empty((3, 3, len(A))) if out is None else out
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        dx = X[b] - X[a]
        dy = Y[b] - Y[a]
        q = planes[k]
        np.subtract(_HALF, X[a], out=q[0])
        q[0] *= dy
        np.subtract(_HALF, Y[a], out=q[1])
        q[1] *= dx
        q[0] -= q[1]
        q[0] *= inv_a
        np.multiply(dy, inv_a, out=q[1])
        q[1] *= _ONE
        np.multiply(dx, inv_a, out=q[2])
        q[2] *= -_ONE
    return planes


def _depth_plane(Z, screen, out=None) -> np.ndarray:
    """(3, t) window-z plane: z_0 + (z_1 - z_0) b_1 + (z_2 - z_0) b_2 (exactly z_0 where the
    corners' depths are equal, so equal-depth triangles tie exactly). out: (3, t) to fill."""
    dz1, dz2 = Z[1] - Z[0], Z[2] - Z[0]
    plane = np.empty(screen.shape[1:]) if out is None else out
    for i in range(3):
        np.multiply(screen[1, i], dz1, out=plane[i])
        plane[i] += screen[2, i] * dz2
    plane[0] += Z[0]
    return plane


def _ccw(cs: _Corners, tri, back) -> np.ndarray:
    """(3, k) the vertex rows of triangles tri, counter-clockwise: back faces with corners 1
    and 2 swapped."""
    rows = cs.tris.T  # usually the faces (m, 3) themselves: whole rows gather fastest
    if rows.flags.c_contiguous:
        T = np.ascontiguousarray(np.take(rows, tri, axis=0).T)
    else:
        T = cs.tris[:, tri]
    if back.any():
        T[1, back], T[2, back] = T[2, back], T[1, back].copy()
    return T


def _visibility(pix, own, cs: _Corners, tri, A, back, W: int, H: int):
    """GL_LESS over the candidates (pix, own): the winners (pixel, triangle), each pixel once.

    Depth is window z, linear in window space (as GL), packed into one int64 key per
    candidate, (z quantised to 30 bits) << 32 | rank, so at equal depth the lowest rank (the
    first triangle GL would draw) wins; fragments beyond the far plane (z > 1) are dropped.
    Only pixels with more than one candidate need a depth test: on a closed mesh with culled
    back faces that is none of them.
    """
    if len(pix) == 0:
        return pix, own
    far = bool((cs.Z > 1.0 - 1e-6).any())  # a corner near or beyond the far plane
    planes_of_all = []

    def depth(sel):
        if not planes_of_all:
            T = _ccw(cs, tri, back)
            screen = _screen_planes([cs.X[t] for t in T], [cs.Y[t] for t in T], A)
            planes_of_all.append(_depth_plane([cs.Z[t] for t in T], screen))
        planes = np.take(planes_of_all[0], own[sel], axis=1)
        p = pix[sel]
        r = np.floor((p + 0.5) * (1.0 / W))
        c = p - r * W
        return (planes[0] + c * planes[1] + r * planes[2]) * _DEPTH_SCALE

    if far:
        near = depth(slice(None)) <= _DEPTH_SCALE
        if not near.all():
            pix, own = pix[near], own[near]
    occupied = np.zeros(H * W, dtype=bool)
    occupied[pix] = True
    if np.count_nonzero(occupied) == len(pix):
        return pix, own  # every pixel has one candidate
    count = np.bincount(pix, minlength=H * W)
    multi = np.flatnonzero(np.take(count, pix) > 1)
    d = depth(multi)
    np.maximum(d, 0.0, out=d)
    key = d.astype(np.int64)
    key <<= 32
    key |= own[multi]
    zbuf = np.full(H * W, _EMPTY, dtype=np.int64)
    p = pix[multi]
    np.minimum.at(zbuf, p, key)
    win = np.ones(len(pix), dtype=bool)
    win[multi[np.take(zbuf, p) != key]] = False
    return pix[win], own[win]


def _fragments(pix, own, tri, A, back, cs: _Corners, faces, W, H) -> Fragments:
    """The Fragments of the winning candidates (pix, own: rows of tri, A, back, see
    ``_raster_range``; faces (m, 3) the mesh's): the visible triangles' planes and corners
    (see ``Fragments``)."""
    seen = np.zeros(len(tri), dtype=bool)
    seen[own] = True
    vis = np.flatnonzero(seen)
    local = np.cumsum(seen) - 1
    pixel_tri = np.take(local, own, out=empty_buffer(len(own), np.int64), mode="clip")
    orig = tri[vis]
    A, back = A[vis], back[vis]
    T = _ccw(cs, orig, back)
    # planes of the counter-clockwise corners, from 1-D gathers, a range of triangles at a
    # time (little temporary memory)
    n = len(vis)
    persp = empty_buffer((3, 3, n))
    iw = np.take(cs.IW, T, out=empty_buffer(T.shape), mode="clip")
    for s0 in range(0, n, _RANGE):
        sl = slice(s0, s0 + _RANGE)
        Tc = T[:, sl]
        # the screen planes, written where the perspective ones go, then weighted there
        screen = persp[:, :, sl]
        XY = np.take(cs.XY, Tc, axis=0)  # (3, t, 2)
        _screen_planes(XY[..., 0], XY[..., 1], A[sl], out=screen)
        screen *= iw[:, None, sl]
    clip_rows = np.zeros(0, dtype=np.int64)
    clip_screen = np.zeros((3, 3, 0))
    clip_depth = np.zeros((3, 0))
    if cs.clipped.size:  # triangles that came out of clipping keep their screen planes
        pos = np.minimum(np.searchsorted(cs.clipped, orig), len(cs.clipped) - 1)
        clip_rows = np.flatnonzero(cs.clipped[pos] == orig)
        Tc = T[:, clip_rows]
        clip_screen = _screen_planes([cs.X[t] for t in Tc], [cs.Y[t] for t in Tc], A[clip_rows])
        clip_depth = _depth_plane([cs.Z[t] for t in Tc], clip_screen)
        b = back[clip_rows]
        clip_screen[1, :, b], clip_screen[2, :, b] = (
            clip_screen[2, :, b],
            clip_screen[1, :, b].copy(),
        )
    if back.any():  # back to the original corner order
        for q in (persp, iw, T):
            q[1, ..., back], q[2, ..., back] = q[2, ..., back], q[1, ..., back].copy()
    face = orig if cs.face is None else cs.face[orig]
    if clip_rows.size:  # corners of clipped triangles: barycentrics in the original face
        M = cs.clip_bary[pos[clip_rows]]  # (c, 3 new corners, 3 original corners)
        # screen-linear barycentrics stay linear in the original face's window coordinates
        # (GL's noperspective): new corner j has M[j, k] w_k / w_j there, w_j = sum_k M w_k
        w_orig = cs.clip_w[pos[clip_rows]]
        Ms = M * w_orig[:, None, :]
        Ms /= Ms.sum(axis=2, keepdims=True)
        clip_screen = np.einsum("jqc,cjk->kqc", clip_screen, Ms)
        persp[:, :, clip_rows] = np.einsum("jqc,cjk->kqc", persp[:, :, clip_rows], M)
        iw[:, clip_rows] = 1.0  # (unused: their screen planes are kept as they are)
        T[:, clip_rows] = faces[face[clip_rows]].T
    return Fragments(
        width=W,
        height=H,
        pixels=pix,
        pixel_tri=pixel_tri,
        tri_face=face,
        tri_corners=T,
        tri_back=back,
        tri_persp=persp,
        tri_iw=iw,
        vertex_z=cs.Z,
        clip_rows=clip_rows,
        clip_screen=clip_screen,
        clip_depth=clip_depth,
    )
