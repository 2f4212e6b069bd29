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
- Triangles less than ``_SMALL`` (8) pixels across whose pixel box holds at most
  ``_BOX_CENTRES`` (16) pixel centres (most of a fine mesh) are grouped by the shape of
  their box (one counting sort) and every centre of the box is tested, all of a group at
  once; with the corners taken relative to the box the edge functions are
  small integers, exact in float32. Bigger triangles are binned by the size class of their
  box's height (1, 2, 3, 4, 6, 8, 12, ...; small classes merged into the next when that
  saves a pass) and every row of the box gets its exact span of covered centres from the
  three edge functions (a centre is covered iff it lies in all three half-rows: one edge
  bounds the span on the left, one on the right, the third either), for all triangles of a
  class at once by broadcasting, in passes of a bounded number of box rows, and only the
  covered pixels are enumerated. Triangles whose bounding box holds no pixel centre, back
  faces (when culled) and zero-area triangles are dropped before any per-pixel work: back
  faces first, by the sign of their exact area, and of a prepared mesh whole clusters of
  them before that (``clusters.py``: a caller's ``maybe_front``).
- Depth (GL_LESS): only pixels with more than one candidate need a test (on a closed mesh
  with culled back faces, none). There window z is interpolated linearly in window space (as
  GL), packed into one int64 key per candidate, (depth quantised to 30 bits) << 32 |
  triangle rank, and the per-pixel minimum wins; triangles are ranked in face order, so at
  equal depth the lowest face index (the first one GL would draw) wins. Fragments with depth
  > 1 (beyond the far plane) are discarded.
- Deferred: the result (``fragments.Fragments``) holds, per covered pixel, only its winning
  triangle, and per visible triangle its barycentrics as planes in the pixel coordinates
  (``planes.py``: screen-linear ones from the exact edge functions, perspective-correct ones
  weighted by 1 / w_clip, both mapped back to the original face's corners when the triangle
  was clipped, ``clip.py``). Interpolation and shading turn per-corner values into
  per-triangle planes and evaluate them once per pixel (``Fragments.evaluate``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import accumulate

import numpy as np

from ..errors import MeshlightError
from ..mesh import frozen, unsigned_max
from .clip import FRUSTUM, NEEDS_CLIP, clip_triangles, cutting_planes, guard_band, outcodes
from .context import Renderer, default_renderer
from .fragments import RUN_SHARE, Fragments, run_starts, spread
from .materials import IdentityMemo
from .pixelsets import PixelSet
from .planes import (
    DEPTH_BITS,
    HALF,
    ONE,
    depth_plane,
    pixel_rows_columns,
    plane_at,
    screen_planes,
)

_DEPTH_SCALE = float(1 << DEPTH_BITS)
_EMPTY = np.iinfo(np.int64).max
# triangles less than _SMALL pixels across with at most _BOX_CENTRES centres in their pixel
# box get every centre of it tested (a span pass costs more than testing a few more centres:
# at 512 x 512, 4 and 16 rather than 4 and 4 made rasterizing icosphere level 6 0.85x as long,
# levels 5 and 7 0.93x)
_SMALL = 8
_BOX_CENTRES = 16
# window coordinates stay within the guard band, at most 2^16 pixels from the image (clip.py),
# so fixed-point coordinates, their differences and edge functions are integers below 2^53
MAX_SIZE = 1 << 16


def _size_class(extent: np.ndarray) -> np.ndarray:
    """The smallest of 1, 2, 3, 4, 6, 8, 12, 16, 24, ... (powers of two and 3/4 of them)
    >= extent (extent >= 1, float), as int32: boxes are padded by less than half."""
    p2 = np.ldexp(1.0, np.frexp(extent - 1.0)[1])  # the power of two >= extent
    return np.where((p2 >= 4.0) & (extent <= 0.75 * p2), 0.75 * p2, p2).astype(np.int32)


@lru_cache(maxsize=1)
def _size_classes() -> tuple[np.ndarray, np.ndarray]:
    """(of (MAX_SIZE + 1,) int8 the size class of each box extent 0 .. MAX_SIZE as a row
    of ``classes`` (c,) int32, the classes ascending; read-only): a frame's classes by one
    gather (frexp and ldexp took 0.8 ms for 20 k triangles) and grouped by a radix sort of
    the int8 rows (a stable sort of the int32 classes took 1.1 ms)."""
    cls = _size_class(np.arange(1.0, MAX_SIZE + 1.0))
    classes, rows = np.unique(cls, return_inverse=True)
    of = np.concatenate([[0], rows]).astype(np.int8)  # (extent 0 does not occur)
    for a in (of, classes):
        a.flags.writeable = False
    return of, classes


@dataclass
class _Corners:
    """Window-space corners: per "vertex" arrays and (3, t) vertex indices per triangle
    (``tris``, C-contiguous).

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


@dataclass(frozen=True, eq=False)
class _BoxHits:
    """The covered centres of one group of small boxes (one box shape, see ``_small_boxes``):
    ``at`` (q,) int32 each hit's triangle as a row of ``start`` and ``own``, ``pos`` (q,)
    int32 its centre within the box, ``start`` (s,) int64 the boxes' first pixels,
    ``offsets`` (c,) int64 the pixel offsets of the box's centres from its first, ``own``
    (s,) the triangles (rows of the range's kept triangles)."""

    at: np.ndarray
    pos: np.ndarray
    start: np.ndarray
    offsets: np.ndarray
    own: np.ndarray


@dataclass(frozen=True, eq=False)
class _Spans:
    """Runs of covered centres of one span pass (see ``_span_pass``), triangle by triangle:
    ``start`` (s,) int64 each span's first pixel, ``own`` (s,) int32 its triangle,
    ``counts`` (s,) int32 > 0 its pixels, ``total`` their sum; ``breaks`` the pixels'
    offsets in the pass where the triangles' size class changes (classes merged into one
    pass, ``_class_groups``): between them the triangles ascend."""

    start: np.ndarray
    own: np.ndarray
    counts: np.ndarray
    total: int
    breaks: list[int]


@dataclass(frozen=True, eq=False)
class _RangeScan:
    """One range of kept triangles (``_kept``) set up and scanned (``_raster_range``): ``tri``
    (k,) the kept triangles (ascending, indices into ``_Corners.tris``), ``A`` (k,) twice their
    fixed-point area (> 0), ``back`` (k,) bool clockwise (scanned with corners 1 and 2
    swapped, see ``_ccw``), and their candidates: ``boxes`` (small triangles) and
    ``spans`` (bigger ones), the triangles as rows of ``tri``."""

    tri: np.ndarray
    A: np.ndarray
    back: np.ndarray
    boxes: list[_BoxHits]
    spans: list[_Spans]


@dataclass(frozen=True, eq=False)
class _SpanSetup:
    """Per-triangle set-up of the span passes, the triangles grouped by size class:
    ``edges`` (11, n) the three edges' span terms (see ``_spans``), ``first`` (n,) each
    box's first pixel, ``cols``, ``rows`` (n,) its size, ``clamped`` (n,) bool the image
    clamped it, ``own`` (n,) the triangles."""

    edges: np.ndarray
    first: np.ndarray
    cols: np.ndarray
    rows: np.ndarray
    clamped: np.ndarray
    own: np.ndarray


def _window(clip4: np.ndarray, width: int, height: int, guard: float | None = None, empty=np.empty):
    """Clip coordinates as 4 rows (x, y, z, w), w > 0 -> (XY (n, 2) fixed point (pixels
    times 2^SUBPIXEL_BITS, rounded to integers held in float64), z window, 1/w).

    With a ``guard`` band half width G (NDC units, ``clip.guard_band``): None (nothing
    computed past it) as soon as a vertex lies outside the near and far planes or the guard
    band (|z| <= w, |x|, |y| <= G w all hold where nothing needs clipping), or is not
    finite (G w < inf and those comparisons, false for NaN, hold only for finite x, y, z, w:
    the caller's test of every coordinate then only on that path).

    A block of ``_WINDOW_BLOCK`` vertices at a time: its rows stay in the cache through
    every step (0.75x the time of whole rows at 655 k vertices; the test of the planes on
    whole rows was half as long again as the rest). The arrays come from ``empty`` (e.g.
    ``Renderer.empty``: fresh arrays of a frame's vertices come as fresh pages in many
    frames)."""
    n = clip4.shape[1]
    inv_w, z = empty(n), empty(n)  # (apart: the fragments keep z alone)
    xy = empty((n, 2))
    scratch = empty((2, min(n, _WINDOW_BLOCK)))
    for s0 in range(0, n, _WINDOW_BLOCK):
        b = slice(s0, min(s0 + _WINDOW_BLOCK, n))
        x, y, zc, w = clip4[:, b]
        iw, t = inv_w[b], scratch[0, : b.stop - s0]
        if guard is not None:  # (tested before 1 / w, which may not exist outside)
            gw = np.multiply(w, guard, out=scratch[1, : b.stop - s0])
            if not (
                gw.max() < np.inf
                and (np.abs(zc, out=t) <= w).all()
                and (np.abs(x, out=t) <= gw).all()
                and (np.abs(y, out=t) <= gw).all()
            ):
                return None
        np.divide(1.0, w, out=iw)
        # snapped to fixed point: x 256 = (x_ndc + 1) (0.5 width 256), exactly as (x_ndc +
        # 1) (0.5 width) then 256 (scaling by 2^8 is exact), rounded to the nearest integer
        np.multiply(x, iw, out=t)
        t += 1.0
        t *= 0.5 * width * ONE
        np.rint(t, out=xy[b, 0])
        np.multiply(y, iw, out=t)
        np.subtract(1.0, t, out=t)
        t *= 0.5 * height * ONE
        np.rint(t, out=xy[b, 1])
        zb = z[b]
        np.multiply(zc, iw, out=zb)
        zb += 1.0
        zb *= 0.5
    return xy, z, inv_w


_WINDOW_BLOCK = 1 << 15  # vertices per block of _window


def corner_rows(faces: np.ndarray) -> np.ndarray:
    """The corners of faces (m, 3) int64 as rows: (3, m) int64 C-contiguous, read-only, made
    once for ``frozen`` faces (a prepared mesh's; kept while they live). A range's corners
    come by 1-D gathers along them: 0.5x the time of gathering whole face rows and
    transposing them (110 k triangles: 0.27 against 0.53 ms), and no take copies a strided
    index first (faces.T: 70 us for each 65 k triangles)."""
    rows = _CORNER_ROWS.get(faces)
    if rows is None or not frozen(faces):
        rows = np.ascontiguousarray(faces.T)
        if frozen(faces):
            rows.flags.writeable = False
            _CORNER_ROWS.put(faces, rows)
    return rows


# (size 256: a memo forgets all once full, and more than 16 meshes rendered in turn would
# copy their corner rows every frame; weak, so a freed mesh's entry goes with it)
_CORNER_ROWS = IdentityMemo(size=256, weak=True)  # frozen faces -> their ``corner_rows``


def _corners(
    clip: np.ndarray, faces: np.ndarray, width: int, height: int, empty=np.empty, inside=False
) -> _Corners:
    """Reject triangles outside the view volume, clip those crossing the near plane or the
    guard band, and snap all corners to fixed point; a MeshlightError if a clip coordinate
    is not finite. clip: (n, 4); empty: where the window coordinates of an unclipped frame
    come from (e.g. ``Renderer.empty``); inside: the caller vouches that nothing needs
    clipping (``rasterize``'s)."""
    g = guard_band(width, height)
    n = len(clip)
    rows = np.ascontiguousarray(clip.T)  # (4, n): x, y, z, w rows
    w = rows[3]
    FT = corner_rows(faces)  # (3, m) contiguous: 1-D gathers of a triangle range's corners
    no_rows = np.zeros(0, dtype=np.int64)
    window = _window(rows, width, height, None if inside else g, empty)
    if window is not None:
        # nothing to cut; triangles off the sides are dropped by their empty pixel boxes
        XY, Z, IW = window
        return _Corners(XY, Z, IW, FT, None, no_rows, np.zeros((0, 3, 3)), np.zeros((0, 3)))
    if not np.isfinite(clip).all():
        raise MeshlightError("vertex positions contain NaN or infinite values")
    oc = outcodes(clip, g)
    ok = (oc & NEEDS_CLIP) == 0
    # vertices that need clipping get harmless window coordinates; only cut triangles use them
    XY, Z, IW = _window(np.where(ok, rows, np.array([[0.0], [0.0], [0.0], [1.0]])), width, height)
    o0, o1, o2 = oc.take(FT)
    live = ((o0 & o1 & o2) & FRUSTUM) == 0
    cut = ((o0 | o1 | o2) & NEEDS_CLIP) != 0
    simple = np.flatnonzero(live & ~cut)
    to_clip = np.flatnonzero(live & cut)
    tris = FT.take(simple, axis=1)
    if to_clip.size == 0:
        return _Corners(XY, Z, IW, tris, simple, no_rows, np.zeros((0, 3, 3)), np.zeros((0, 3)))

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
        np.concatenate([tris, new_tris], axis=1).take(order, axis=1),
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
    renderer: Renderer | None = None,
    *,
    faces_checked: bool = False,
    maybe_front: np.ndarray | None = None,
    inside: bool = False,
) -> Fragments:
    """Rasterize triangles given by clip coordinates (n, 4) float64 and faces (m, 3) int64.

    width, height: the image size in pixels (rasterize at the supersampled size to
    supersample). Back faces (clockwise in GL's window) are skipped when cull_backfaces.
    renderer: whose memory and tuning to use (None: ``default_renderer()``); the
    fragments keep it. faces_checked: the caller vouches that the faces index the rows of
    clip (a mesh's, ``Mesh.check``): not checked again. maybe_front: None, or the faces
    (k,) intp ascending that may face the viewer, when culling back faces: the caller
    vouches that every other face's fixed-point window area is <= 0
    (``clusters.cluster_frame``), so only these are culled face by face (where no
    triangle needs clipping; else all are). inside: the caller vouches that every clip
    coordinate is finite and needs no clipping (|z| <= w, |x|, |y| <= G w,
    ``clip.guard_band``; ``clusters.cluster_frame``): not tested per vertex. Returns the
    ``Fragments`` of the nearest (GL_LESS) triangle at every pixel centre.
    """
    rd = default_renderer() if renderer is None else renderer
    maybe_front = maybe_front if cull_backfaces else None
    faces, W, H, cs, done = _scanned(
        clip, faces, width, height, cull_backfaces, rd, faces_checked, maybe_front, inside
    )
    # kept triangles of all ranges, ascending in face order (their index is the GL_LESS rank)
    tri, A, back = (_joined_ranges([getattr(d, k) for d in done]) for k in ("tri", "A", "back"))
    # the candidates of all ranges, written once into their final arrays: first the small
    # boxes' centres of all ranges, then the spans of all ranges
    offsets = [0, *accumulate(len(d.tri) for d in done)]
    boxes = [(b, off) for d, off in zip(done, offsets, strict=False) for b in d.boxes]
    spans = [(sp, off) for d, off in zip(done, offsets, strict=False) for sp in d.spans]
    del done  # (each part of the scan is dropped once written out: they do not add up)
    h = sum(len(b.at) for b, _ in boxes)
    n = h + sum(sp.total for sp, _ in spans)
    # the spans' pixel counts, where they are few enough for evaluate's runs; there the
    # spans' pixels get no triangle of their own unless asked (``Fragments.span_tri``)
    runs = h + sum(len(sp.counts) for sp, _ in spans)
    few_runs = runs * RUN_SHARE <= n
    span_counts = [sp.counts for sp, _ in spans] if few_runs else None
    pix = rd.empty(n, np.int64)
    own = rd.empty(h if few_runs else n, np.int64)
    at = 0
    for b, offset in _drained(boxes):
        q = len(b.at)
        _write_boxes(b, pix[at : at + q], own[at : at + q], offset)
        at += q
    # the triangles with a candidate (usually the visible ones), marked from the spans
    # rather than their pixels; own then becomes their rows among them
    seen = np.zeros(len(tri), dtype=bool)
    seen[own[:at]] = True
    span_own = [sp.own + offset for sp, offset in spans]  # rows of tri
    for rows_own in span_own:
        seen[rows_own] = True
    local = seen.cumsum() - 1
    local.take(own[:at], out=own[:at], mode="clip")
    span_bounds = [at]  # (the span passes, cut at their breaks: Fragments.span_bounds)
    span_tri = []  # (few_runs: each span's triangle, a row of the seen ones)
    span_start = []  # (and its first pixel)
    for (sp, _), rows_own in _drained(list(zip(spans, span_own, strict=True))):
        end = at + sp.total
        if few_runs:
            span_tri.append(local.take(rows_own))
            span_start.append(sp.start)
            spread(sp.start, sp.counts, pix[at:end], steps=True)
        else:
            _expand_spans(sp.start, local[rows_own], sp.counts, pix[at:end], own[at:end])
        span_bounds += [at + b for b in sp.breaks]
        at = end
        span_bounds.append(at)
    del spans, span_own
    if few_runs:
        span_counts = _joined_ranges(span_counts) if span_counts else np.zeros(0, np.int32)
        span_tri = _joined_ranges(span_tri) if span_tri else np.zeros(0, np.int64)
        span_start = _joined_ranges(span_start) if span_start else np.zeros(0, np.int64)
    vis = seen.nonzero()[0]
    spans_left = _SpansLeft(span_start, span_tri, span_counts) if few_runs else None
    pix, own, vis, rows = _visibility(pix, own, vis, cs, tri, A, back, W, H, rd, spans_left)
    # (the depth test keeps the candidates' order; the bounds hold while it drops none)
    bounds = np.array(span_bounds, np.int64) if len(pix) == n else None
    if bounds is None:  # (span_counts is None unless few_runs)
        span_counts = None
    if len(own) == len(pix):  # (every pixel's triangle: none left to the spans)
        span_tri = None
    return _fragments(
        pix, own, vis, tri, A, back, cs, faces, W, H, rd, rows, bounds, span_counts, span_tri
    )


def _joined_ranges(parts: list[np.ndarray]) -> np.ndarray:
    """The ranges' arrays ``parts`` end to end: the one part itself when there is one range
    (every frame below ``Tuning.triangle_range`` triangles: no copy)."""
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _drained(items: list):
    """The items of ``items`` in order, each removed from the list as it is handed out (so
    it is freed once its user drops it, not when the whole list goes)."""
    items.reverse()
    while items:
        yield items.pop()


def _scanned(
    clip,
    faces,
    width: int,
    height: int,
    cull_backfaces: bool,
    rd: Renderer,
    faces_checked=False,
    maybe_front=None,
    inside=False,
):
    """Check the arguments of ``rasterize`` and scan them: (faces (m, 3) int64, W, H, the
    ``_Corners``, one ``_RangeScan`` per range of triangles). faces_checked, maybe_front,
    inside: as ``rasterize``'s. (That the clip coordinates are finite ``_corners`` finds
    out.)"""
    clip = np.asarray(clip, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3:  # (else the caller's array: corner_rows' key)
        faces = faces.reshape(-1, 3)
    W, H = int(width), int(height)
    if not (1 <= W <= MAX_SIZE and 1 <= H <= MAX_SIZE):
        raise MeshlightError(
            f"the rasterized image (size x samples) must be 1 to {MAX_SIZE} pixels a side, "
            f"got {W}x{H}"
        )
    if clip.ndim != 2 or clip.shape[1] != 4:
        raise MeshlightError(f"clip coordinates must have shape (n, 4), got {clip.shape}")
    if not faces_checked and unsigned_max(faces) >= len(clip):
        raise MeshlightError(f"face indices must lie in [0, {len(clip) - 1}]")

    cs = _corners(clip, faces, W, H, rd.empty, inside)
    t = cs.tris.shape[1]
    big = t >= rd.tuning.threaded_triangles
    # (the faces are the triangles where nothing is clipped: cs.face is None)
    subset = maybe_front if cs.face is None else None
    kept, A = _kept(cs, cull_backfaces, rd, big, subset)
    # contiguous ranges of the kept triangles (in face order; how many depends on the job
    # only, so the result does not depend on the threads; small enough for their
    # temporaries to stay in cache) run in a few threads when there are many (NumPy releases
    # the GIL). Ranged after the culling, not before: a range's set-up and scan cost about
    # 300 NumPy calls whatever its size, and most of a closed mesh's triangles face away or
    # hold no centre (icosphere level 7 at 512 x 512: 123 k of 328 k kept, 2 ranges instead
    # of 5; level 8: 491 k of 1.31 M, 8 instead of 20)
    k = len(kept)
    n_ranges = max(1, -(-k // rd.tuning.triangle_range))
    ranges = [(0, k)]
    if n_ranges > 1:
        cuts = np.linspace(0, k, n_ranges + 1).astype(np.int64).tolist()
        ranges = list(zip(cuts[:-1], cuts[1:], strict=True))

    def work(r):
        return _raster_range(cs, kept[r[0] : r[1]], A[r[0] : r[1]], cull_backfaces, W, H, rd)

    return faces, W, H, cs, rd.map(work, ranges, big=big)


_AREA_BLOCK = 1 << 14  # triangles per block of _kept's areas: (3, b) complex in the L2 cache


def _kept(cs: _Corners, cull_backfaces: bool, rd: Renderer, big: bool, subset=None):
    """The triangles of ``cs`` to scan: (kept (k,) intp ascending, A (k,) twice their signed
    fixed-point area), the front faces (A > 0) when culling back faces, else every triangle
    of non-zero area; only among ``subset`` (ascending triangles) unless it is None.

    A = (Y1 - Y0)(X2 - X0) - (X1 - X0)(Y2 - Y0) = -Im(conj(u) v), u = Z1 - Z0, v = Z2 - Z0
    with Z = X + iY: A > 0 <=> counter-clockwise in GL's window (y up) <=> front facing
    (exact: integer products below 2^53). Blocks of ``_AREA_BLOCK`` triangles (in threads
    when ``big``), the corners as complex numbers gathered from the contiguous corner rows.
    """
    t = cs.tris.shape[1] if subset is None else len(subset)
    areas = rd.empty(t)
    Z = cs.XY.view(np.complex128)[:, 0]

    def block(s0: int) -> None:
        sl = slice(s0, min(s0 + _AREA_BLOCK, t))
        n = sl.stop - s0
        z = rd.empty((3, n), np.complex128)
        for k in range(3):  # (a 1-D slice of each row: a (3, b) slice is copied by take)
            corners = cs.tris[k, sl] if subset is None else cs.tris[k].take(subset[sl])
            Z.take(corners, out=z[k], mode="clip")
        u, v = z[1], z[2]
        u -= z[0]
        v -= z[0]
        np.conjugate(u, out=u)
        u *= v
        np.negative(u.imag, out=areas[sl])

    rd.map(block, range(0, t, _AREA_BLOCK), big)
    keep = areas > 0 if cull_backfaces else areas != 0
    kept = keep.nonzero()[0]
    A = areas.take(kept, out=rd.empty(len(kept)), mode="clip")
    return (kept if subset is None else subset.take(kept)), A


def rasterize_at(
    clip: np.ndarray,
    faces: np.ndarray,
    width: int,
    height: int,
    pixels: np.ndarray,
    cull_backfaces: bool = True,
    renderer: Renderer | None = None,
) -> Fragments:
    """``rasterize`` (same arguments) at the pixel centres ``pixels`` (k,) int64 flat
    indices r * width + c (any order, repeats allowed) only: the ``Fragments`` of those of
    them that a triangle covers, each once and in ascending order, with the same triangle
    and the same planes as ``rasterize`` gives them.

    For depth renders of which few pixels are read (a shadow map: the texels the camera's
    samples look up). Exact: the scan is ``rasterize``'s (the same triangles, box tests and
    spans), and only its candidates at other pixels are never enumerated (a span is cut to
    the wanted pixels inside it by their ranks in the set of wanted ones, ``PixelSet``); a pixel's
    GL_LESS winner depends on its own candidates only, and these are resolved by the same
    keys from the same depth planes as ``_visibility``'s; the winners' planes are computed
    triangle by triangle (``_fragments``), so from the same numbers by the same operations
    whatever other triangles the record holds.
    """
    want = PixelSet.of(pixels, int(width) * int(height))
    slot, frags = rasterize_in(clip, faces, width, height, want, cull_backfaces, renderer)
    return frags.reordered(np.argsort(slot))  # (ascending)


def rasterize_in(
    clip: np.ndarray,
    faces: np.ndarray,
    width: int,
    height: int,
    want: PixelSet,
    cull_backfaces: bool = True,
    renderer: Renderer | None = None,
) -> tuple[np.ndarray, Fragments]:
    """``rasterize_at`` at the pixels of ``want`` (a ``PixelSet`` of the width x height
    image), for callers that look the result up by the set's ranks: (slot (P,) int64 each
    fragment's row of ``want.members``, the ``Fragments``; in no particular order)."""
    return fragments_in(scan(clip, faces, width, height, cull_backfaces, renderer), want)


@dataclass(frozen=True, eq=False)
class Scan:
    """``rasterize``'s scan of triangles (``scan``), kept for lookups at any pixels
    (``fragments_in``): ``faces`` (m, 3) int64, the image ``width`` x ``height``, the
    ``_Corners``, one ``_RangeScan`` per range of triangles (``ranges``), their kept
    triangles ``tri``, ``A``, ``back`` (k,) end to end (a triangle's row there is its
    GL_LESS rank), the ``renderer`` whose memory and tuning the lookups use, and
    ``row_spans`` (height,) int64 the spans starting in each image row (what a band of rows
    costs a lookup besides its pixels: ``shadowmap.DepthMap``'s bands) or None (not
    counted: ``scan``'s count_rows)."""

    faces: np.ndarray
    width: int
    height: int
    corners: _Corners
    ranges: list[_RangeScan]
    tri: np.ndarray
    A: np.ndarray
    back: np.ndarray
    renderer: Renderer
    row_spans: np.ndarray | None


def scan(
    clip: np.ndarray,
    faces: np.ndarray,
    width: int,
    height: int,
    cull_backfaces: bool = True,
    renderer: Renderer | None = None,
    count_rows: bool = False,
) -> Scan:
    """The ``Scan`` of ``rasterize``'s triangles (same arguments): every triangle culled, set
    up and scanned to its candidates (boxes and spans), no pixel resolved yet. It does not
    depend on the pixels looked up, so a shadow map makes it before they are known.
    count_rows: count the spans starting in each row too (``Scan.row_spans``, else None:
    0.3 ms at 126 k spans, for lookups in bands only)."""
    rd = default_renderer() if renderer is None else renderer
    faces, W, H, cs, done = _scanned(clip, faces, width, height, cull_backfaces, rd)
    tri, A, back = (_joined_ranges([getattr(d, k) for d in done]) for k in ("tri", "A", "back"))
    row_spans = None
    if count_rows:
        row_spans = np.zeros(H, np.int64)
        for sp in (sp for d in done for sp in d.spans):
            row_spans += np.bincount(sp.start // W, minlength=H)
    return Scan(faces, W, H, cs, done, tri, A, back, rd, row_spans)


def fragments_in(
    sc: Scan, want: PixelSet, band: tuple[int, int] | None = None
) -> tuple[np.ndarray, Fragments]:
    """``rasterize_in`` from the scan ``sc`` at the pixels of ``want`` (of its image) in
    ``band`` = (first, end) flat pixel indices on row boundaries (multiples of the width;
    None: every pixel): (slot (P,) int64 each fragment's row of ``want.members``, the
    ``Fragments``). Bands of one scan are independent (a pixel's candidates all lie in its
    row, a span never leaves its row), so they may be resolved in threads, each the same
    bits as the whole."""
    W, rd = sc.width, sc.renderer
    lo, hi = (0, len(want.members)) if band is None else want.rank(np.array(band)).tolist()
    slot, own = _candidates_at(want, sc.ranges, band, lo, rd)
    slot, own = _nearest_at(
        slot, own, want.members[lo:hi], sc.corners, sc.tri, sc.A, sc.back, W, rd
    )
    local, vis = _rows_of(own, len(sc.tri), rd)
    pix = want.members[lo:hi].take(slot, out=rd.empty(len(slot), np.int64), mode="clip")
    frags = _fragments(
        pix, local, vis, sc.tri, sc.A, sc.back, sc.corners, sc.faces, W, sc.height, rd
    )
    if lo:
        slot += lo
    return slot, frags


def _candidates_at(
    want: PixelSet, done: list[_RangeScan], band: tuple[int, int] | None, lo: int, rd: Renderer
) -> tuple[np.ndarray, np.ndarray]:
    """The scanned ranges' candidates at the pixels of ``want`` in ``band`` (see
    ``fragments_in``; ``lo`` the members below it): (slot (q,) int64 each one's row of
    ``want.members`` minus lo, own (q,) int64 its triangle, a row of the ranges' kept
    triangles, concatenated). A span start .. start + counts - 1 holds the slots
    rank(start) .. rank(start + counts) - 1: no other pixel of it is enumerated."""
    slot, own = [], []
    offsets = [0, *accumulate(len(d.tri) for d in done)]
    spans = [(sp, off) for d, off in zip(done, offsets, strict=False) for sp in d.spans]
    for d, off in zip(done, offsets, strict=False):
        for b in d.boxes:
            p = b.start.take(b.at) + b.offsets.take(b.pos)
            held = want.contains(p)
            if band is not None:
                held &= (p >= band[0]) & (p < band[1])
            k = np.flatnonzero(held)
            r = want.rank(p[k])
            r -= lo
            slot.append(r)
            own.append(b.own.take(b.at[k]) + off)
    if band is not None:  # the spans in the band: a span lies in its first pixel's row
        spans = [(_band_spans(sp, *band), off) for sp, off in spans]
    if spans:  # every span's ends ranked in one call, its slots as running sums
        s = sum(len(sp.start) for sp, _ in spans)
        ends = rd.empty(2 * s, np.int64)  # the spans' first pixels, then their ends
        span_own = rd.empty(s, np.int64)
        at = 0
        for sp, off in spans:
            q = slice(at, at + len(sp.start))
            ends[q] = sp.start
            np.add(sp.start, sp.counts, out=ends[s + at : s + q.stop])
            np.add(sp.own, off, out=span_own[q])
            at = q.stop
        ranks = want.rank(ends, out=ends)
        count = np.subtract(ranks[s:], ranks[:s], out=ranks[s:])
        k = np.flatnonzero(count)  # (most spans of a small triangle hold no wanted pixel)
        n = count.take(k, out=rd.empty(len(k), np.int64), mode="clip")
        total = int(n.sum())
        slot.append(rd.empty(total, np.int64))
        own.append(rd.empty(total, np.int64))
        first = ranks.take(k, out=rd.empty(len(k), np.int64), mode="clip")
        first -= lo
        span_own = span_own.take(k, out=rd.empty(len(k), np.int64), mode="clip")
        _expand_spans(first, span_own, n, slot[-1], own[-1])
    return _joined(slot, rd), _joined(own, rd)


def _band_spans(sp: _Spans, p0: int, p1: int) -> _Spans:
    """The spans of ``sp`` whose first pixel lies in p0 .. p1 - 1 (without ``breaks``:
    the lookups, its only users, do not read them)."""
    k = np.flatnonzero((sp.start >= p0) & (sp.start < p1))
    counts = sp.counts.take(k)
    return _Spans(sp.start.take(k), sp.own.take(k), counts, int(counts.sum()), [])


def _joined(parts: list[np.ndarray], rd: Renderer) -> np.ndarray:
    """The int64 arrays ``parts`` end to end, in pooled memory (``rd.empty``: a fresh
    array of a lookup's size page-faults its memory in every frame, a seventh of the
    lookup's time): the one part itself if there is one."""
    if len(parts) == 1:
        return parts[0]
    out = rd.empty(sum(len(q) for q in parts), np.int64)
    if parts:
        np.concatenate(parts, out=out)
    return out


def _nearest_at(slot, own, wanted, cs: _Corners, tri, A, back, W: int, rd: Renderer):
    """GL_LESS over candidates at the pixels ``wanted`` (their rows ``slot``, their triangles
    ``own``: rows of tri, A, back), as ``_visibility`` resolves them: the winners (slot,
    own), each slot once. The same depth keys from the same planes (computed only for the
    triangles that need a depth: triangle by triangle, so the same numbers); fragments
    beyond the far plane dropped under the same condition. The big temporaries are pooled
    (``rd.empty``: see ``_joined``)."""
    if len(slot) == 0:
        return slot, own
    far = bool((cs.Z > 1.0 - 1e-6).any())
    count = np.bincount(slot, minlength=len(wanted))
    seen = np.zeros(len(tri), dtype=bool)

    def pooled(a, rows, dtype=np.int64):
        # a gather into pooled memory (fresh arrays of the candidates' size page-faulted in
        # every frame); mode "clip" (the rows are valid) gathers unbuffered
        return a.take(rows, out=rd.empty(len(rows), dtype), mode="clip")

    def depth(o, s):
        """(k,) the depth values (before the key's rounding) of candidates of triangles o
        (k,) (rows of tri) at slots s (k,): q0 + c q1 + r q2 of each one's depth plane at
        its pixel's column c and row r, in that order (the same bits as written out)."""
        row = pooled(local, o)
        r, c = pixel_rows_columns(pooled(wanted, s), W, rd.empty)
        d = plane_at(planes, row, c, r, rd.empty(len(o)), rd.empty(len(o)))
        d *= _DEPTH_SCALE
        return d

    def contested():
        at = count.take(slot, out=rd.empty(len(slot), np.int64), mode="clip")
        return np.flatnonzero(np.greater(at, 1, out=rd.empty(len(slot), bool)))

    if far:
        seen[own] = True
    else:
        multi = contested()
        if len(multi) == 0:
            return slot, own  # every pixel has one candidate
        own_multi = pooled(own, multi)
        seen[own_multi] = True  # only the contested pixels' triangles need a depth
    rows = np.flatnonzero(seen)
    T = _ccw(cs, tri[rows], back[rows])
    screen = screen_planes([cs.X[t] for t in T], [cs.Y[t] for t in T], A[rows])
    planes = depth_plane([cs.Z[t] for t in T], screen)
    local = np.cumsum(seen) - 1
    if far:
        near = depth(own, slot) <= _DEPTH_SCALE
        slot, own = slot[near], own[near]
        count = np.bincount(slot, minlength=len(wanted))
        multi = contested()
        own_multi = pooled(own, multi)
    s = pooled(slot, multi)
    d = depth(own_multi, s)
    np.maximum(d, 0.0, out=d)
    key = rd.empty(len(d), np.int64)
    np.copyto(key, d, casting="unsafe")  # (d.astype(np.int64), in pooled memory)
    key <<= 32
    key |= own_multi
    zbuf = rd.empty(len(wanted), np.int64)
    zbuf.fill(_EMPTY)
    np.minimum.at(zbuf, s, key)
    win = rd.empty(len(slot), bool)
    win.fill(True)
    lost = np.not_equal(pooled(zbuf, s), key, out=rd.empty(len(s), bool))
    win[multi[lost]] = False
    # the winners' rows once, then two gathers: 4x faster than two np.compress (each
    # finds the rows again, slowly: 1.3 ms for 220 k candidates)
    kept = np.flatnonzero(win)
    return pooled(slot, kept), pooled(own, kept)


def _raster_range(
    cs: _Corners, tri: np.ndarray, A: np.ndarray, cull_backfaces: bool, W: int, H: int, rd
) -> _RangeScan:
    """Set up and scan the kept triangles ``tri`` (k,) of ``cs`` (twice their signed areas
    ``A`` (k,), ``_kept``; see ``_RangeScan``).

    The corners stay as (3, k, 2) arrays of x, y pairs (whole pairs gather fastest); pooled
    temporaries (no page faults).
    """
    T = cs.tris.take(tri, axis=1, out=rd.empty((3, len(tri)), cs.tris.dtype), mode="clip")
    XY = cs.XY.take(T, axis=0, out=rd.empty((*T.shape, 2)), mode="clip")  # (3, k, 2)
    if cull_backfaces:  # (every kept one has A > 0)
        back = np.zeros(len(tri), dtype=bool)
    else:
        back = A < 0
    if back.any():  # every kept triangle counter-clockwise: swap 1, 2
        Z = XY.view(np.complex128)[..., 0]  # (x, y pairs as one: 1-D masks are fast)
        _swap_where(Z[1], Z[2], back)
        A = np.abs(A)
    # pixel bounding box (k, 2) of the candidate centres, (column, row) pairs, clamped to
    # the image; small: less than _SMALL pixels across (at most _SMALL x _SMALL centres)
    bmin, bmax = rd.empty((2, len(tri), 2))
    np.minimum(np.minimum(XY[0], XY[1], out=bmin), XY[2], out=bmin)
    np.maximum(np.maximum(XY[0], XY[1], out=bmax), XY[2], out=bmax)
    small = _both(np.subtract(bmax, bmin) < _SMALL * ONE)
    inv = 1.0 / ONE
    bmin -= HALF
    bmin *= inv
    np.ceil(bmin, out=bmin)
    np.maximum(bmin, 0.0, out=bmin)
    bmax -= HALF
    bmax *= inv
    np.floor(bmax, out=bmax)
    for i, end in enumerate((W - 1, H - 1)):  # (a last axis of 2 broadcasts slowly)
        np.minimum(bmax[:, i], end, out=bmax[:, i])
    ok = _both(bmin <= bmax)  # else no pixel centre in the box: nothing to scan
    boxes, spans = _scan(XY, bmin, bmax, small, ok, W, H, rd)
    return _RangeScan(tri, A, back, boxes, spans)


def _both(pairs: np.ndarray) -> np.ndarray:
    """(k,) bool: both of each row of pairs (k, 2) bool (C-contiguous), the pair read as one
    16-bit word (one contiguous pass, not an and of two strided columns)."""
    return pairs.view(np.uint16)[:, 0] == 0x0101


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


def _scan(XY, bmin, bmax, small, ok, W, H, rd: Renderer):
    """The pixel centres covered by counter-clockwise triangles (XY (3, t, 2) fixed point,
    pixel boxes from bmin to bmax (t, 2) (column, row), ``small`` (t,) bool: less than
    _SMALL pixels across, ``ok`` (t,) bool: the box holds a centre): (the covered centres of
    the small boxes, [_BoxHits, ...], and the spans of the bigger triangles, [_Spans, ...]),
    the triangles as rows of the t.

    One stable counting sort groups the triangles: small boxes of at most _BOX_CENTRES
    centres by shape (code (columns - 1) * _SMALL + rows - 1), then the bigger ones (in
    order), then the empty."""
    n_shapes = _SMALL * _SMALL
    code = np.subtract(bmax, bmin)
    key = code[:, 0] * _SMALL
    key += code[:, 1]
    np.putmask(key, ~small, n_shapes)
    np.putmask(key, ~ok, n_shapes + 1)
    key = _GROUP.take(key.astype(np.int8))  # boxes of more centres: scanned by spans
    perm = np.argsort(key, kind="stable")  # a radix sort
    bounds = np.bincount(key, minlength=n_shapes + 2).cumsum().tolist()
    boxes, spans = [], []
    if bounds[n_shapes - 1]:
        boxes = _small_boxes(perm[: bounds[n_shapes - 1]], bounds[:n_shapes], XY, bmin, W, rd)
    if bounds[n_shapes] > bounds[n_shapes - 1]:
        spans = _spans(perm[bounds[n_shapes - 1] : bounds[n_shapes]], XY, bmin, bmax, W, H, rd)
    return boxes, spans


def _small_boxes(order, bounds, XY, bmin, W, rd: Renderer) -> list[_BoxHits]:
    """Triangles ``order``, less than _SMALL pixels across, grouped by box shape (group g
    ends at bounds[g]): test every centre of their boxes.

    All of a group's centres at once, with the corners relative to the box's first centre:
    coordinates and edge functions are then integers below 2^24, which float32 holds
    exactly. Returns one ``_BoxHits`` per group."""
    s = len(order)
    b0 = bmin.take(order, axis=0)  # (s, 2)
    start = b0[:, 1] * W
    start += b0[:, 0]
    start = start.astype(np.int64)
    b0 *= ONE
    b0 += HALF
    rel = XY.take(order, axis=1, out=rd.empty((3, s, 2)), mode="clip")
    rel -= b0
    # x and y rows P (2, 3, s), then edge k, from corner a = k + 1 to b = k + 2: its vector
    # D = P_b - P_a and its function at the first centre, the cross product
    # base = x_b y_a - y_b x_a (= dx y_a - dy x_a: each product below 2^24, exact)
    P, D, tmp = rd.empty((3, 2, 3, s), np.float32)
    np.copyto(P, rel.transpose(2, 0, 1))
    base = rd.empty((3, s), np.float32)
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        np.subtract(P[:, b], P[:, a], out=D[:, k])
        np.multiply(P[0, b], P[1, a], out=base[k])
        base[k] -= np.multiply(P[1, b], P[0, a], out=tmp[0, k])
    dx, dy = D
    # the top-left bias: a top or left edge has dy > 0, or dy = 0 and dx < 0, that is
    # 2^12 dy - dx > 0 (|dx|, |dy| < 2^11: the triangle is less than _SMALL pixels across;
    # exact); any other edge's centres on it are outside (3 calls instead of 7)
    key = np.multiply(dy, 4096.0, out=tmp[1])
    key -= dx
    base -= key <= 0.0
    # E_k at centre (i, j) of the box (row i, column j) is base + i step_i + j step_j,
    # compared with 0 as base + i step_i >= -j step_j (exact: small integers), so a group's
    # tests are one comparison of a (rows, 1, t) by a (1, columns, t) array per edge
    D *= -ONE  # step_i, -step_j
    out = []
    for g, (s0, s1) in enumerate(zip([0, *bounds[:-1]], bounds, strict=True)):
        if s0 == s1:
            continue
        nc, nr, m = g // _SMALL + 1, g % _SMALL + 1, s1 - s0
        if g == 0:  # boxes of one centre (most of a very fine mesh's): base >= 0 is the test
            tests = np.greater_equal(base[:, s0:s1], 0.0)
            inside = np.logical_and(tests[0], tests[1], out=tests[0])
            inside &= tests[2]
            at = inside.nonzero()[0].astype(np.int32)
            at += s0
            out.append(_BoxHits(at, np.zeros(len(at), np.int32), start, _box_offsets(g, W), order))
            continue
        # the three edges' tests at once, (3, rows, columns, m), then and-ed: 6 calls a
        # group instead of 13
        row = np.multiply(_STEPS[:nr], dx[:, None, s0:s1])
        row += base[:, None, s0:s1]
        col = np.multiply(_STEPS[:nc], dy[:, None, s0:s1])
        tests = np.greater_equal(row[:, :, None], col[:, None])
        inside = np.logical_and(tests[0], tests[1], out=tests[0])
        inside &= tests[2]
        # (centre, triangle) pairs, centres row by row; int32 division is fast (libdivide)
        at = inside.ravel().nonzero()[0].astype(np.int32)
        pos = at // m
        at -= pos * m
        at += s0
        out.append(_BoxHits(at, pos, start, _box_offsets(g, W), order))
    return out


def _write_boxes(hits: _BoxHits, pix_out, own_out, offset: int) -> None:
    """Small boxes' hits -> their pixels in pix_out (q,) int64 and their triangles plus
    ``offset`` in own_out (q,) int64, written in place."""
    hits.start.take(hits.at, out=pix_out, mode="clip")  # ("clip": valid rows; unbuffered)
    pix_out += hits.offsets.take(hits.pos)
    hits.own.take(hits.at, out=own_out, mode="clip")
    own_out += offset


_STEPS = np.arange(_SMALL, dtype=np.float32)[:, None]  # (_SMALL, 1): 0, 1, 2, ...
_STEPS.flags.writeable = False
# the group of each key of _scan (a small box's shape code, then "bigger" and "empty"):
# itself, or "bigger" for a shape of more than _BOX_CENTRES centres
_GROUP = np.arange(_SMALL * _SMALL + 2, dtype=np.int8)
_CENTRES = np.multiply.outer(np.arange(1, _SMALL + 1), np.arange(1, _SMALL + 1)).reshape(-1)
_GROUP[: _SMALL * _SMALL][_CENTRES > _BOX_CENTRES] = _SMALL * _SMALL
_GROUP.flags.writeable = False


@lru_cache(maxsize=64)
def _box_offsets(shape: int, W: int) -> np.ndarray:
    """The pixel offsets (c,) int64 of the centres of a small box of shape code
    (columns - 1) * _SMALL + rows - 1 from its first, row by row, in an image W wide
    (read-only, cached: the same few shapes every frame)."""
    nc, nr = shape // _SMALL + 1, shape % _SMALL + 1
    out = (np.arange(nr)[:, None] * W + np.arange(nc)).reshape(-1)
    out.flags.writeable = False
    return out


def _spans(sel, XY, bmin, bmax, W, H, rd: Renderer) -> list[_Spans]:
    """Triangles sel, bigger ones: every row of the box gets its exact span of covered
    centres, for all triangles of a size class (box height, see _size_class) at once.
    Returns one ``_Spans`` per pass (see ``_span_pass``)."""
    n = len(sel)
    of, classes = _size_classes()
    extent = bmax[:, 1].take(sel) - bmin[:, 1].take(sel)
    extent += 1.0
    row = of.take(extent.astype(np.intp), mode="clip")  # (extents are 1 .. H)
    perm = np.argsort(row, kind="stable")  # the triangles grouped by class (radix sort)
    order, cls = sel[perm], classes.take(row[perm])
    # per-triangle set-up in pooled blocks (it lives through all the passes)
    lo, hi = bmin.take(order, axis=0), bmax.take(order, axis=0)
    per = rd.empty((4, n))
    cmin, cols, rows, first = per
    np.copyto(cmin, lo[:, 0])
    rmin = lo[:, 1]
    # a box the image clamped: its spans are clamped too (see _span_pass)
    clamped = (cmin == 0.0) | (hi[:, 0] == W - 1) | (hi[:, 1] == H - 1)
    np.subtract(hi[:, 0], cmin, out=cols)
    cols += 1.0
    np.subtract(hi[:, 1], rmin, out=rows)
    rows += 1.0
    np.multiply(rmin, W, out=first)
    first += cmin  # the box's first pixel
    work = rd.empty((4, 3, n))
    XYo = XY.take(order, axis=1)
    np.copyto(work[2], XYo[..., 0])
    np.copyto(work[3], XYo[..., 1])
    Xa, Ya, dx, dy = _edges(work[2].copy(), work[3].copy(), out=work)
    # top-left edges of a counter-clockwise (GL window) triangle, in image coordinates: a
    # centre exactly on any other edge is outside (a bias of one unit)
    bias = ~((dy > 0) | ((dy == 0) & (dx < 0)))
    # edge functions at the first candidate centre (cmin, rmin), exact (integers < 2^53):
    # E_k(c, r) = dy_k (256 c + 128 - X_a) - dx_k (256 r + 128 - Y_a)
    e0 = np.subtract(cmin * ONE + HALF, Xa, out=rd.empty((3, n)))
    e0 *= dy
    np.subtract(rmin * ONE + HALF, Ya, out=Xa)
    Xa *= dx
    e0 -= Xa
    e0 -= bias
    dx *= -ONE  # the step of E_k down a column
    # Span form of edge k in a box row: E + j sc >= 0 <=> j >= t (sc > 0) or j <= t (sc < 0)
    # for t = E / -sc (sc = 256 dy, the step along a row), the division correctly rounded: the
    # numerator is an integer below 2^53, so t is never rounded across an integer and ceil /
    # floor are exact. A horizontal edge (sc = 0) acts as a lower bound with sc = 2^-40:
    # t <= 0 (no bound) when E >= 0, t >= 2^40 (empty) else. The edge with the largest sc is
    # a lower bound ("a"), the one with the smallest an upper bound ("c"), the third ("b")
    # either.
    sc = dy
    sc *= -ONE  # -sc, the divisor
    np.putmask(sc, sc == 0.0, -(2.0**-40))
    col = rd.iota(n)
    a = _first_extreme(sc, np.less) * n + col
    c = _first_extreme(sc, np.greater) * n + col
    b = 3 * n + 3 * col - a - c  # (the three flat indices of a column sum to 3 n + 3 col)
    setup = rd.empty((11, n))
    for i, (q, k) in enumerate(((e0, a), (dx, a), (sc, a), (e0, b), (dx, b), (sc, b), (e0, c))):
        q.reshape(-1).take(k, out=setup[i])
    ea, sa, na, eb, sb, nb, ec = setup[:7]
    lob, hib, scc, nc = setup[7:]
    dx.reshape(-1).take(c, out=scc)
    sc.reshape(-1).take(c, out=nc)
    ec += nc  # edge c gives 1 + the last column: E + -sc over -sc is t + 1, exactly
    upper = nb > 0.0  # b bounds the span above: no lower bound, and 1 + its floor above
    lob.fill(0.0)
    np.putmask(lob, upper, -np.inf)
    hib.fill(np.inf)
    np.putmask(hib, upper, 1.0)
    tri = _SpanSetup(setup, first, cols, rows, clamped, order)

    # the work: passes of at most ``span_cells`` box rows (rows x triangles), a band of rows
    # of one triangle when it is taller than that
    cells = rd.tuning.span_cells
    changes = np.flatnonzero(np.diff(cls)) + 1  # where the class changes (the _Spans breaks)
    out = []
    for s0, s1, ph in _class_groups(cls, rd.tuning.merge_rows):
        per, band = max(1, cells // ph), min(ph, cells)
        for c0 in range(s0, s1, per):
            for r0 in range(0, ph, band):
                g = slice(c0, min(c0 + per, s1))
                out.append(_span_pass(g, r0, min(band, ph - r0), tri, W, rd, changes))
    return out


def _first_extreme(rows: np.ndarray, better) -> np.ndarray:
    """(n,) intp: argmin (``better`` np.less) or argmax (np.greater) of rows (3, n) along
    axis 0, the first of equal ones as NumPy's; three times faster than its axis-0 reduction
    (which runs three values at a time)."""
    r0, r1, r2 = rows
    one = better(r1, r0)
    best = np.where(one, r1, r0)
    return np.where(better(r2, best), 2, one.astype(np.intp))


def _expand_spans(start, own, counts, pix_out, own_out, offset: int = 0) -> None:
    """Spans (start (s,) int64 first pixel, own (s,) int triangle, counts (s,) int32 > 0
    pixels) -> their pixels start_q, start_q + 1, ... in pix_out (sum counts,) int64 and the
    triangle of each plus ``offset`` in own_out (int64), in place (``fragments.spread``:
    no temporary of the pixels' size)."""
    if len(start) == 0:
        return
    at = run_starts(counts)  # (made once for both)
    spread(start, counts, pix_out, steps=True, at=at)
    spread(own, counts, own_out, offset, at=at)


def _class_groups(cls: np.ndarray, merge_rows: int):
    """The runs of triangles to scan with one box height: [(first, end, height), ...] for
    ``cls`` (t,) ascending size classes. A small run joins the next one (padded to its
    height) when that adds fewer than ``merge_rows`` box rows: a pass costs about that much in
    call overhead."""
    starts = (np.flatnonzero(np.diff(cls)) + 1).tolist()
    runs = list(zip([0, *starts], [*starts, len(cls)], cls[[0, *starts]].tolist(), strict=True))
    out = []
    for s0, s1, ph in runs:
        if out and (out[-1][1] - out[-1][0]) * (ph - out[-1][2]) < merge_rows:
            s0 = out.pop()[0]
        out.append((s0, s1, ph))
    return out


def _span_pass(g: slice, r0, ph, tri: _SpanSetup, W, rd: Renderer, changes) -> _Spans:
    """Rows r0 .. r0 + ph of the boxes of the triangles g: their exact spans, triangle by
    triangle (``own`` from ``tri.own``; see ``_expand_spans``), and where among them the
    size class changes (``changes``: the triangles, in the set-up's order, that start a
    class). The work arrays are (rows, triangles): the long axis last.

    In a row of its box a triangle's span is bounded by its edges alone: the box is its
    pixel bounding box, and rows past its last (the size class pads the boxes) are empty.
    Only where the image clamped a box (``clamped``) are the spans clamped to it too.

    Fewer triangles than rows (a few big ones: low levels): the work arrays are (triangles,
    rows) instead, the same operations on each cell: the rows are then the long axis, and
    the spans come out triangle by triangle without the transposed copies. (The (384, 8)
    pass of a level-0 frame at 512 x 512 made 25 ufunc calls of 384 inner loops of 8; the
    passes of levels 0-3 at 512 x 512, CPU min alternated in one process: 152 -> 116,
    194 -> 165, 302 -> 282, 514 -> 501 us.)"""
    first, cols, rows, clamped, own = tri.first, tri.cols, tri.rows, tri.clamped, tri.own
    n = g.stop - g.start
    tall = n < ph
    if tall:  # per-triangle terms as (n, 1) columns, the rows as a (1, ph) row
        first, cols, rows = (q[g, None] for q in (first, cols, rows))
        ea, sa, na, eb, sb, nb, ec, lob, hib, sc, nc = (q[g, None] for q in tri.edges)
        ii = np.arange(r0, r0 + ph, dtype=np.float64)[None, :]
        lo, hi, t = rd.empty((3, n, ph))  # (pooled: no page faults)
    else:
        first, cols, rows = first[g], cols[g], rows[g]
        ea, sa, na, eb, sb, nb, ec, lob, hib, sc, nc = (q[g] for q in tri.edges)
        ii = np.arange(r0, r0 + ph, dtype=np.float64)[:, None]
        lo, hi, t = rd.empty((3, ph, n))  # (pooled: no page faults)
    np.multiply(ii, sa, out=t)  # edge a: the first column >= t
    t += ea
    t /= na
    np.ceil(t, out=lo)
    np.multiply(ii, sb, out=t)  # edge b: either
    t += eb
    t /= nb
    np.ceil(t, out=hi)
    hi += lob
    np.maximum(lo, hi, out=lo)
    np.floor(t, out=t)
    t += hib
    np.multiply(ii, sc, out=hi)  # edge c: 1 + the last column <= t + 1
    hi += ec
    hi /= nc
    np.floor(hi, out=hi)
    np.minimum(hi, t, out=hi)
    if clamped[g].any():
        np.maximum(lo, 0.0, out=lo)
        np.minimum(hi, cols, out=hi)
        np.copyto(hi, -np.inf, where=ii >= rows)
    hi -= lo  # the covered centres of each row (<= 0: none)
    np.multiply(ii, W, out=t)
    t += first
    t += lo  # the first pixel of each row's span
    if tall:  # (triangle by triangle already)
        counts, start = hi, t
    else:
        counts, start = rd.empty((2, n, ph))  # triangle by triangle
        np.copyto(counts, hi.T)
        np.copyto(start, t.T)
    keep = (counts > 0.0).ravel().nonzero()[0]
    counts = counts.take(keep).astype(np.int32)
    start = start.take(keep).astype(np.int64)
    keep = keep.astype(np.int32)
    keep //= ph
    keep += g.start
    breaks = []
    cuts = changes[(changes > g.start) & (changes < g.stop)]
    if len(cuts):  # (keep rises: each cut's first span by a search, its pixel by a sum)
        ends = counts.cumsum(dtype=np.int64)
        breaks = [int(ends[i - 1]) if i else 0 for i in keep.searchsorted(cuts).tolist()]
    return _Spans(start, own.take(keep).astype(np.int32), counts, int(counts.sum()), breaks)


def _ccw(cs: _Corners, tri, back, empty=np.empty) -> np.ndarray:
    """(3, k) the vertex rows of triangles tri, counter-clockwise: back faces with corners 1
    and 2 swapped (in memory from ``empty``, e.g. ``Renderer.empty``)."""
    T = cs.tris.take(tri, axis=1, out=empty((3, len(tri)), cs.tris.dtype), mode="clip")
    if back.any():
        _swap_where(T[1], T[2], back)
    return T


def _swap_where(a: np.ndarray, b: np.ndarray, where: np.ndarray) -> None:
    """Swap the entries of a and b (the same shape, in place) where ``where`` (bool,
    broadcast to them): 5-10x faster than swapping boolean-indexed copies."""
    a_or_b = np.where(where, b, a)
    np.copyto(b, a, where=where)
    np.copyto(a, a_or_b)


def _visibility(
    pix, local, vis, cs: _Corners, tri, A, back, W: int, H: int, rd: Renderer, spans=None
):
    """GL_LESS over the candidates (pix, local: rows of vis, the triangles (rows of tri, A,
    back) with a candidate): the winners (pixel, its triangle as a row of the new vis, vis),
    each pixel once, and ``Fragments.pixel_rows`` (or None). spans: None, or the spans of
    the candidates after local's (``_SpansLeft``), whose triangles are spread out only if a
    depth test needs them (else local is handed back as it came).

    Depth is window z, linear in window space (as GL), packed into one int64 key per
    candidate, (z quantised to 30 bits) << 32 | rank, so at equal depth the lowest rank (the
    first triangle GL would draw) wins; fragments beyond the far plane (z > 1) are dropped.
    Only pixels with more than one candidate need a depth test: on a closed mesh with culled
    back faces that is none of them. That every pixel has one is tested on a map of the image
    with each pixel's candidate (``Fragments.pixel_rows``, kept for the compositor) when the
    image is composed by one gather (``Tuning.gathered_compose``), else on a boolean image
    or, given the spans, by sorting them (``_disjoint``).
    """
    if len(pix) == 0:
        return pix, local, vis, None
    far = bool((cs.Z > 1.0 - 1e-6).any())  # a corner near or beyond the far plane
    P = len(pix)
    if not far:
        rows = None
        if H * W <= rd.tuning.gathered_compose:
            rows = rd.empty(H * W, np.intp)
            rows.fill(P)
            rows[pix] = rd.iota(P)
            one = np.count_nonzero(rows != P) == P
        elif spans is not None:
            one = _disjoint(pix[: len(local)], spans.start, spans.counts)
        else:
            occupied = np.zeros(H * W, dtype=bool)
            occupied[pix] = True
            one = np.count_nonzero(occupied) == P
        if one:
            return pix, local, vis, rows  # every pixel has one candidate
    if spans is not None:
        head, local = local, rd.empty(P, np.int64)
        local[: len(head)] = head
        spread(spans.tri, spans.counts, local[len(head) :])
    own = vis.take(local)  # the candidates' ranks
    planes_of_all = []

    def depth(sel):
        if not planes_of_all:
            T = _ccw(cs, tri, back)
            screen = screen_planes([cs.X[t] for t in T], [cs.Y[t] for t in T], A)
            planes_of_all.append(depth_plane([cs.Z[t] for t in T], screen))
        rows = own[sel]
        r, c = pixel_rows_columns(pix[sel], W, rd.empty)
        d = plane_at(planes_of_all[0], rows, c, r, rd.empty(len(rows)), rd.empty(len(rows)))
        d *= _DEPTH_SCALE
        return d

    if far:
        near = depth(slice(None)) <= _DEPTH_SCALE
        if not near.all():
            pix, own = pix[near], own[near]
        occupied = np.zeros(H * W, dtype=bool)
        occupied[pix] = True
        if np.count_nonzero(occupied) == len(pix):
            return (pix, *_rows_of(own, len(tri), rd), None)
    count = np.bincount(pix, minlength=H * W)
    multi = np.flatnonzero(count.take(pix) > 1)
    d = depth(multi)
    np.maximum(d, 0.0, out=d)
    key = d.astype(np.int64)
    key <<= 32
    key |= own[multi]
    zbuf = np.full(H * W, _EMPTY, dtype=np.int64)
    p = pix[multi]
    np.minimum.at(zbuf, p, key)
    win = np.ones(len(pix), dtype=bool)
    win[multi[zbuf.take(p) != key]] = False
    return (pix[win], *_rows_of(own[win], len(tri), rd), None)


@dataclass(frozen=True, eq=False)
class _SpansLeft:
    """The span passes' candidates as spans (where they are few and long: ``rasterize``'s
    few_runs): ``start`` (s,) int64 each span's first pixel, ``tri`` (s,) int64 its
    triangle (a row of the triangles with a candidate), ``counts`` (s,) int32 its pixels."""

    start: np.ndarray
    tri: np.ndarray
    counts: np.ndarray


def _disjoint(pixels: np.ndarray, start: np.ndarray, counts: np.ndarray) -> bool:
    """Whether no pixel lies twice among the single pixels ``pixels`` (h,) and the spans
    start (s,) .. start + counts - 1 (counts (s,) > 0): the (start, count) pairs sorted
    (one sort of the keys start 2^17 + count: pixels < 2^32, counts <= 2^16), each span
    must end by the next one's start. For a big image's few long spans the sort costs less
    than a boolean image (2048^2 level 5, 236 k spans: the image's 4 MB, 3 M bytes of it
    scattered, took 6.4 ms)."""
    h = len(pixels)
    keys = np.empty(h + len(start), np.int64)
    np.left_shift(pixels, 17, out=keys[:h])
    keys[:h] += 1
    np.left_shift(start, 17, out=keys[h:])
    keys[h:] += counts
    keys.sort()
    first = np.right_shift(keys, 17)
    keys &= (1 << 17) - 1
    keys += first  # each span's end
    return bool((first[1:] >= keys[:-1]).all())


def _rows_of(own, t: int, rd: Renderer):
    """Triangles own (P,) (rows of a table of t) -> (local (P,) int64 the row of each among
    vis, vis (v,) the triangles that occur, ascending)."""
    seen = np.zeros(t, dtype=bool)
    seen[own] = True
    local = seen.cumsum() - 1
    rows = local.take(own, out=rd.empty(len(own), np.int64), mode="clip")
    return rows, seen.nonzero()[0]


def _fragments(
    pix,
    pixel_tri,
    vis,
    tri,
    A,
    back,
    cs: _Corners,
    faces,
    W,
    H,
    rd: Renderer,
    rows=None,
    span_bounds=None,
    span_counts=None,
    span_tri=None,
) -> Fragments:
    """The Fragments of the winning candidates (pix, pixel_tri: rows of vis, the visible
    triangles as rows of tri, A, back, see ``_raster_range``; faces (m, 3) the mesh's): the
    visible triangles' planes and corners (see ``Fragments``); rows, span_bounds,
    span_counts, span_tri: its ``pixel_rows``, ``span_bounds``, ``span_counts`` and
    ``span_tri`` (pixel_tri then the first pixels' only: ``Fragments.head_tri``)."""
    # (every array the frame's triangles' size in pooled memory: fresh ones come as fresh
    # pages, a page fault per 4 kB, in many frames; "clip": the rows are valid, unbuffered)
    n = len(vis)
    orig = tri.take(vis, out=rd.empty(n, tri.dtype), mode="clip")
    A = A.take(vis, out=rd.empty(n, A.dtype), mode="clip")
    back = back.take(vis, out=rd.empty(n, bool), mode="clip")
    T = _ccw(cs, orig, back, rd.empty)
    # planes of the counter-clockwise corners, from 1-D gathers, a range of triangles at a
    # time (little temporary memory; in threads for a big job)
    persp = rd.empty((3, 3, n))
    iw = cs.IW.take(T, out=rd.empty(T.shape), mode="clip")
    step = rd.tuning.triangle_range

    def planes_of(s0: int) -> None:
        sl = slice(s0, min(s0 + step, n))
        # the screen planes, written where the perspective ones go, then weighted there
        screen = persp[:, :, sl]
        XY = rd.empty((3, sl.stop - s0, 2))
        for k in range(3):  # (1-D slices of T's rows: take copies a (3, t) slice first)
            cs.XY.take(T[k, sl], axis=0, out=XY[k], mode="clip")
        screen_planes(XY[..., 0], XY[..., 1], A[sl], out=screen, empty=rd.empty)
        screen *= iw[:, None, sl]

    rd.map(planes_of, range(0, n, step), big=n >= rd.tuning.threaded_triangles)
    clip_rows = np.zeros(0, dtype=np.int64)
    clip_screen = np.zeros((3, 3, 0))
    clip_depth = np.zeros((3, 0))
    if cs.clipped.size:  # triangles that came out of clipping keep their screen planes
        pos = np.minimum(np.searchsorted(cs.clipped, orig), len(cs.clipped) - 1)
        clip_rows = np.flatnonzero(cs.clipped[pos] == orig)
        Tc = T[:, clip_rows]
        clip_screen = screen_planes([cs.X[t] for t in Tc], [cs.Y[t] for t in Tc], A[clip_rows])
        clip_depth = depth_plane([cs.Z[t] for t in Tc], clip_screen)
        b = back[clip_rows]
        clip_screen[1, :, b], clip_screen[2, :, b] = (
            clip_screen[2, :, b],
            clip_screen[1, :, b].copy(),
        )
    if back.any():  # back to the original corner order
        for q in (persp, iw, T):
            _swap_where(q[1], q[2], back)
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
        head_tri=pixel_tri,
        tri_face=face,
        tri_corners=T,
        tri_back=back,
        tri_persp=persp,
        tri_iw=iw,
        vertex_z=cs.Z,
        clip_rows=clip_rows,
        clip_screen=clip_screen,
        clip_depth=clip_depth,
        renderer=rd,
        pixel_rows=rows,
        span_bounds=span_bounds,
        span_counts=span_counts,
        span_tri=span_tri,
    )
