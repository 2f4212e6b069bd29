"""Shadow maps (``render.shadows = "map"``): a depth render from each light, then a depth
comparison per fragment in the light's window, as OpenGL's GL_ARB_shadow does.

Everything is in the camera's eye space (the shaders' points are, and lights are given so):
a map's ``matrix`` takes eye-space points to the light's clip space.

- The light's view (``light_matrices``): a directional light looks along its direction with
  an orthographic box fitted to the occluders' vertices (glOrtho, 1% margin each way); a
  spot with a cutoff up to ``SPOT_MAP_CUTOFF`` looks down its spot direction with a square
  perspective of field of view 2 x cutoff + 2 degrees (gluPerspective; the cone fits inside);
  a point light (and a wider spot) renders the six 90-degree faces of a cube around it,
  along the eye-space axes +x, -x, +y, -y, +z, -z, and a point is looked up in the face of
  its largest component of p - light (first of the six on a tie). The near and far planes
  are fitted to the occluders too (``_near_far``).
- The depth render (``depth_map``): the rasterizer itself, at size x size texel centres,
  every face drawn (no culling), GL_LESS, rendered only at the texels looked up
  (``DepthMap``: ``raster.scan`` once, which a big map of one view starts in a helper
  thread as it is made (a cube's faces at their first lookup; a face nothing looks up is
  never rendered), then ``raster.fragments_in`` at the texels, in bands of rows, one per
  thread: the same triangle and depth there as a full render); each fragment's window z is
  offset as glPolygonOffset(slope_bias, bias) offsets it, by slope_bias m + bias r, m =
  max(|dz/dx|, |dz/dy|) its triangle's depth slope per texel (OpenGL allows this bound;
  Mesa uses it) and r = 2^-24 (``scene.tables.DEPTH_UNIT``), clamped to [0, 1] and
  quantised to 24 bits, as a GL_DEPTH_COMPONENT24 texture stores it; texels nothing covers
  hold 1.
- The lookup (``visibility``): the point's light-window texel (GL_NEAREST), a fragment lit
  where its depth r <= the texel's depth (GL_TEXTURE_COMPARE_FUNC GL_LEQUAL), with r clamped
  to [0, 1]; a point outside the map or behind the light is lit (GL_CLAMP_TO_BORDER with a
  border depth of 1). Percentage-closer filtering (``pcf`` n > 1) averages the comparisons of
  the n x n texels at offsets (i - (n - 1) / 2) texels, i = 0 .. n - 1, around the point.

The matrices are shared with the Mesa replay (``gl_shadow_replay``), which renders the same
maps through OpenGL depth textures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..camera import transform_rows
from ..scene import ShadowMapSpec
from ..scene.tables import DEPTH_UNIT
from .context import Renderer, default_renderer
from .lights import EyeLight, EyeLights, dot
from .pixelsets import PixelSet
from .planes import pixel_rows_columns, plane_at
from .raster import Scan, fragments_in, scan

SPOT_MAP_CUTOFF = 60.0
"""Spots with a cutoff up to this (degrees) get one perspective map, wider ones a cube."""

DEPTH_LEVELS = (1 << 24) - 1
"""A 24-bit depth texture's largest value: depths are stored as k / DEPTH_LEVELS."""

CUBE_AXES = np.array(
    [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ]
)
"""The six cube faces' viewing directions (eye space), in face order."""


@dataclass(frozen=True, eq=False)
class LightView:
    """One depth render's camera: ``matrix`` (4, 4) eye -> the light's clip space
    (projection @ view) and ``axis`` (3,) the view direction (a cube face's axis)."""

    matrix: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True, eq=False)
class DepthMap:
    """One map of ``size`` x ``size`` texels, rendered only where it is looked up (``depth``):
    ``clip`` (n, 4) the occluders' vertices in the light's clip space, ``faces`` (m, 3),
    ``bias`` and ``slope_bias`` the polygon offset (``ShadowMapSpec``), ``renderer`` whose
    memory and tuning the render uses, ``scanned`` () -> the depth render's ``raster.Scan``
    (``Renderer.later``: a big map's is made in a helper thread from the moment the map is,
    as it does not depend on the lookups)."""

    size: int
    clip: np.ndarray
    faces: np.ndarray
    bias: float
    slope_bias: float
    renderer: Renderer
    scanned: Callable[[], Scan]

    def depth(self, texels: np.ndarray) -> np.ndarray:
        """The stored depth (clamped to [0, 1], quantised to 24 bits, 1 where nothing is) at
        flat texel indices (k,) int64 (row 0 at the top, as images): see ``stored_at``."""
        stored, rank = self.stored_at(texels)
        return np.take(stored, rank, out=self.renderer.empty(len(texels)), mode="clip")

    def stored_at(self, texels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The stored depths of the distinct texels of ``texels`` (k,) int64, (d,) float64,
        and each texel's row there (k,) int64 (``depth`` is the one gathered by the other).

        Each call renders the map at these texels only (``raster.fragments_in``: the same
        triangle at each texel and the same depth plane as the full depth render, bit for
        bit), so a lookup's rendering costs what its texels cost, not what the map's millions
        do (the texel set adds one pass over a byte per texel). A big map's texels are
        resolved in bands of rows (``_bands``), in threads: each texel's depth is its own
        band's, the same bits. Its arrays are the renderer's pooled memory (``rd.empty``)."""
        size, rd = self.size, self.renderer
        big = len(texels) >= rd.tuning.threaded_lookups  # (the set's per-texel steps)
        chunks = rd.chunks(len(texels), big)
        want, rank = PixelSet.ranked(
            texels, size * size, rd.empty, lambda work: rd.map(work, chunks, big)
        )
        sc = self.scanned()  # (made meanwhile in a helper thread, for a big map)
        stored = rd.empty(len(want.members))  # one per distinct texel (no map-sized table)
        stored.fill(1.0)

        def resolve(band: tuple[int, int] | None) -> None:
            slot, frags = fragments_in(sc, want, band)
            if len(frags.pixels):
                stored[slot] = self._quantised(frags)  # (the bands' slots are disjoint)

        bands = self._bands(want.members, sc)
        rd.map(resolve, bands, big=len(bands) > 1)
        return stored, rank

    def _bands(self, members: np.ndarray, sc: Scan) -> list[tuple[int, int] | None]:
        """The bands of map rows (first, end) flat texel indices whose texels ``members``
        (ascending) are resolved at once: one per thread, of about equal work, for a map
        of at least ``Tuning.threaded_map_texels`` texels; else [None] (the whole map, in
        the caller's thread).

        A row's work is taken as its texels looked up plus the spans starting there
        (``Scan.row_spans``: an occluder's footprint, where the depth tests are). A map
        2048 frame's two bands (CPU, minima of 25, load 3): cut by texels alone (at row
        1086) 6.4 and 8.7 ms, by texels and spans (row 1109) 6.8 and 7.7 ms.
        """
        n, tuning = self.size, self.renderer.tuning
        parts = tuning.threads if n * n >= tuning.threaded_map_texels else 1
        if parts <= 1 or len(members) < parts:
            return [None]
        texels = np.diff(np.searchsorted(members, np.arange(n + 1) * n))  # per row
        work = np.cumsum(texels + sc.row_spans)
        rows = np.searchsorted(work, np.arange(1, parts) * (work[-1] / parts))
        cuts = [0, *(rows * n).tolist(), n * n]
        return [(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]

    def _quantised(self, frags) -> np.ndarray:
        """(P,) the offset, clamped, 24-bit depth at each of the fragments' texels."""
        q = np.array(frags.tri_depth)  # z = q0 + c q1 + r q2 per texel column c and row r
        slope = np.maximum(np.abs(q[1]), np.abs(q[2]))
        q[0] += self.slope_bias * slope + self.bias * DEPTH_UNIT
        # each step into pooled memory, in the rasterizer's order: the same bits
        p, empty = frags.pixels, self.renderer.empty
        r, c = pixel_rows_columns(p, self.size, empty)
        z = plane_at(q, frags.pixel_tri, c, r, empty(len(p)), empty(len(p)))
        np.clip(z, 0.0, 1.0, out=z)
        z *= DEPTH_LEVELS
        np.rint(z, out=z)
        z /= DEPTH_LEVELS
        return z

    @property
    def dense(self) -> np.ndarray:
        """(size, size) every texel's stored depth (for pictures and tests)."""
        n = self.size * self.size
        return self.depth(np.arange(n, dtype=np.int64)).reshape(self.size, self.size)


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """A light's maps: ``views`` (1 or 6 ``LightView``), ``maps`` (one ``DepthMap`` per
    view), and ``position`` (3,) the light's eye-space position for a cube (None: one
    map)."""

    views: tuple[LightView, ...]
    maps: tuple[DepthMap, ...]
    position: np.ndarray | None


def _frame(f: np.ndarray) -> np.ndarray:
    """(3, 3) rows s, u, -f: a right-handed camera frame looking along unit f."""
    helper = np.eye(3)[int(np.argmin(np.abs(f)))]
    s = np.cross(f, helper)
    s /= np.linalg.norm(s)
    return np.stack([s, np.cross(s, f), -f])


def _view(frame: np.ndarray, origin: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = frame
    m[:3, 3] = -frame @ origin
    return m


def _ortho(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """glOrtho mapping the box lo .. hi of view coordinates (z negative ahead) onto the cube."""
    (l, b, zmin), (r, t, zmax) = lo, hi
    n, f = -zmax, -zmin
    m = np.eye(4)
    m[0, 0], m[0, 3] = 2.0 / (r - l), -(r + l) / (r - l)
    m[1, 1], m[1, 3] = 2.0 / (t - b), -(t + b) / (t - b)
    m[2, 2], m[2, 3] = -2.0 / (f - n), -(f + n) / (f - n)
    return m


def _perspective(half_angle: float, near: float, far: float) -> np.ndarray:
    g = 1.0 / np.tan(half_angle)
    m = np.zeros((4, 4))
    m[0, 0] = m[1, 1] = g
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)): the least and greatest coordinates of points (n, 3), n >= 1."""
    # a column at a time: NumPy reduces an (n, 3) array along axis 0 three values at a time,
    # 25x slower here (1 ms a frame for 10 k vertices); min and max are exact, so the same
    lo = np.array([points[:, i].min() for i in range(3)])
    hi = np.array([points[:, i].max() for i in range(3)])
    return lo, hi


def _near_far(origin: np.ndarray, points: np.ndarray, depth: np.ndarray) -> tuple[float, float]:
    """Near and far planes for a light at ``origin`` whose occluders' vertices have view
    depths ``depth``: far 1% beyond the deepest, near below the occluders' box (so no
    occluder is clipped) and at least far / 1000 (the depth precision)."""
    far = 1.01 * float(depth.max()) if len(depth) else 1.0
    far = far if far > 0.0 else 1.0
    lo, hi = bounds(points)
    gap = float(np.linalg.norm(np.maximum(np.maximum(lo - origin, origin - hi), 0.0)))
    return max(far * 1e-3, 0.5 * gap / np.sqrt(3.0)), far


def light_matrices(light: EyeLight, points: np.ndarray) -> tuple[LightView, ...]:
    """The depth renders of one light for occluders with eye-space vertices ``points``
    (n, 3): one ``LightView`` (directional light, narrow spot) or six (a cube)."""
    if light.kind == "directional":
        f = -light.position[:3] / np.linalg.norm(light.position[:3])
        frame = _frame(f)
        lo, hi = bounds(points)
        centre = 0.5 * (lo + hi)
        q = transform_rows(_view(frame, centre), points.T, 3)  # (3, n) light view
        lo, hi = q.min(axis=1), q.max(axis=1)
        extent = (hi - lo).max()
        # (the box's own size, not 1: a map of a scene 1e-12 across was all margin)
        tiny = 1e-12 * (extent + np.abs(centre).max()) + np.finfo(float).tiny
        pad = 0.01 * np.maximum(hi - lo, extent) + tiny
        return (LightView(_ortho(lo - pad, hi + pad) @ _view(frame, centre), f),)
    origin = light.position[:3] / light.position[3]
    cutoff = np.degrees(np.arccos(np.clip(light.spot_cos_cutoff, -1.0, 1.0)))
    if light.kind == "spot" and cutoff <= SPOT_MAP_CUTOFF:
        f = light.spot_direction / np.linalg.norm(light.spot_direction)
        near, far = _near_far(origin, points, dot(points, f) - float(np.dot(origin, f)))
        proj = _perspective(np.radians(cutoff + 1.0), near, far)
        return (LightView(proj @ _view(_frame(f), origin), f),)
    d = points - origin
    a = np.abs(d)  # (the largest of each row's three column by column: see bounds)
    near, far = _near_far(origin, points, np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]))
    proj = _perspective(np.pi / 4.0, near, far)
    return tuple(LightView(proj @ _view(_frame(a), origin), a) for a in CUBE_AXES)


def depth_map(
    view: LightView,
    points: np.ndarray,
    faces: np.ndarray,
    spec: ShadowMapSpec,
    renderer: Renderer | None = None,
    ahead: bool = True,
) -> DepthMap:
    """The occluders' (eye-space vertices ``points`` (n, 3), ``faces`` (m, 3)) depth map
    seen by ``view``, offset by slope_bias m + bias r (rendered where it is looked up:
    ``DepthMap.depth``); ``renderer`` None: the default one. ``ahead``: a big map's scan
    may start in a helper thread now (see ``DepthMap``), for a map sure to be looked up;
    else it is made at the first lookup."""
    rd = default_renderer() if renderer is None else renderer
    clip = transform_rows(view.matrix, points.T, 4).T
    faces = np.asarray(faces, dtype=np.int64)
    n = spec.size
    big = n * n >= rd.tuning.threaded_map_texels  # (see DepthMap._bands)

    def scanned() -> Scan:
        # every face (no culling); the spans' rows counted for bands of rows
        return scan(clip, faces, n, n, False, rd, count_rows=big and rd.tuning.threads > 1)

    later = rd.later(scanned, big and ahead)
    return DepthMap(n, clip, faces, spec.bias, spec.slope_bias, rd, later)


def shadow_maps(
    points: np.ndarray,
    faces: np.ndarray,
    lights: EyeLights,
    spec: ShadowMapSpec,
    renderer: Renderer | None = None,
) -> list[ShadowMap]:
    """Every light's maps of the occluders (eye-space vertices ``points`` (n, 3), ``faces``
    (m, 3)). A cube's six are rendered only once looked up (none ahead in a helper thread):
    the points lit by a light above a scene fall on a few faces (the area light of
    ``meshlight sample scene/shadows`` with maps: 51 of its 102 maps looked up nowhere)."""
    out = []
    for li in lights:
        views = light_matrices(li, points)
        ahead = len(views) == 1
        maps = tuple(depth_map(v, points, faces, spec, renderer, ahead) for v in views)
        position = None if len(views) == 1 else li.position[:3] / li.position[3]
        out.append(ShadowMap(views, maps, position))
    return out


def _light_window(view: LightView, points: np.ndarray, size: int, out: np.ndarray):
    """Points (k, 3) in the light's window, into the rows of ``out`` (4, k) (the fourth is
    scratch): (x, y) texel coordinates (rows from the top), r window depth clamped to
    [0, 1], and ahead (k,) bool in front of the light (None: all, an orthographic view)."""
    m = view.matrix
    if np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        # an orthographic view (directional light): w is exactly 1, so skipping its row and
        # the division by it (a third of the work) gives the same bits
        x, y, z = transform_rows(m, points.T, 3, out=out[:3])  # (no BLAS: lights.py)
        ahead = None
    else:
        x, y, z, w = transform_rows(m, points.T, 4, out=out)
        ahead = w > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(ahead, 1.0 / w, 0.0)
        for q in (x, y, z):
            q *= inv
    # (x_ndc + 1) size / 2, (1 - y_ndc) size / 2, (z_ndc + 1) / 2: in place in the rows,
    # the same operations in the same order as written out
    x += 1.0
    x *= 0.5 * size
    np.subtract(1.0, y, out=y)
    y *= 0.5 * size
    z += 1.0
    z *= 0.5
    np.clip(z, 0.0, 1.0, out=z)
    return x, y, z, ahead


def _texels(x, y, ahead, size: int, rd: Renderer, outside: np.ndarray, texel: np.ndarray):
    """The texels under light-window points x, y (k,): into ``outside`` (k,) bool off the
    map or behind the light (lit: the border), and ``texel`` (k,) int64 the flat index, 0
    where outside; temporaries in ``rd``'s pooled memory."""
    k = len(x)
    col, row = np.floor(x, out=rd.empty(k)), np.floor(y, out=rd.empty(k))
    inside, test = rd.empty(k, bool), rd.empty(k, bool)
    np.greater_equal(col, 0, out=inside)
    for q, op, bound in ((col, np.less, size), (row, np.greater_equal, 0), (row, np.less, size)):
        inside &= op(q, bound, out=test)
    if ahead is not None:
        inside &= ahead
    row *= size
    row += col
    np.putmask(row, np.logical_not(inside, out=outside), 0.0)
    np.copyto(texel, row, casting="unsafe")  # (row.astype(np.int64), in place)


def _compare(view: LightView, depth: DepthMap, points: np.ndarray, pcf: int) -> np.ndarray:
    """(k,) the fraction of the pcf x pcf texel comparisons that find points (k, 3) lit.

    The points' own work (their light window, texels and comparisons) in chunks
    (``Renderer.chunks``), in threads from ``Tuning.threaded_lookups`` points; the map is
    rendered once, at every comparison's texel. Arrays from the map's renderer's pool."""
    size, rd, n = depth.size, depth.renderer, len(points)
    offsets = np.arange(pcf) - 0.5 * (pcf - 1)
    shifts = [(ox, oy) for oy in offsets for ox in offsets]
    window = rd.empty((4, n))
    outside = rd.empty((len(shifts), n), bool)
    at = rd.empty((len(shifts), n), np.int64)  # every comparison's texel: one lookup

    def look(sl: slice) -> None:
        x, y, _, ahead = _light_window(view, points[sl], size, window[:, sl])
        # (an offset of 0 is not added: x + 0 differs from x only at -0, which floors alike)
        for k, (ox, oy) in enumerate(shifts):
            tx, ty = x + ox if ox else x, y + oy if oy else y
            _texels(tx, ty, ahead, size, rd, outside[k, sl], at[k, sl])

    big = n >= rd.tuning.threaded_lookups
    chunks = rd.chunks(n, big)
    rd.map(look, chunks, big)
    stored, rank = depth.stored_at(at.reshape(-1))
    rank = rank.reshape(len(shifts), n)
    r, lit = window[2], rd.empty(n)

    def compare(sl: slice) -> None:
        m = sl.stop - sl.start
        hit, out, d = rd.empty(m, bool), lit[sl], rd.empty(m)
        for k in range(len(shifts)):
            np.take(stored, rank[k, sl], out=d, mode="clip")  # (each comparison's depth)
            np.less_equal(r[sl], d, out=hit)
            hit |= outside[k, sl]
            if k:
                out += hit
            else:
                np.copyto(out, hit)  # (0 + hit, exactly)
        if pcf > 1:
            out *= 1.0 / (pcf * pcf)

    rd.map(compare, chunks, big)
    return lit


def visibility(maps: list[ShadowMap], points: np.ndarray, pcf: int = 1) -> np.ndarray:
    """(k, L) each light's shadow-map visibility at eye-space points (k, 3) in [0, 1]."""
    points = np.asarray(points, dtype=np.float64)
    out = np.empty((len(points), len(maps)))
    for i, sm in enumerate(maps):
        if sm.position is None:
            out[:, i] = _compare(sm.views[0], sm.maps[0], points, pcf)
            continue
        face = cube_faces(points - sm.position)
        for j, view in enumerate(sm.views):
            sel = np.flatnonzero(face == j)
            if len(sel):  # (a face nothing looks up is never rendered)
                out[sel, i] = _compare(view, sm.maps[j], points[sel], pcf)
    return out


def cube_faces(d: np.ndarray) -> np.ndarray:
    """(k,) intp: the cube face (a row of ``CUBE_AXES``) of each of directions d (k, 3): the
    first of the six largest d . axis, as np.argmax of d @ CUBE_AXES.T, which are exactly
    +-d_i: the first axis of the largest |d_i|, its face + for d_i >= 0, else - (a matrix
    product and an argmax along rows of six took 40 % of an area light's lookups)."""
    a = np.abs(d)
    x, y, z = a.T
    axis = np.where(y > x, 1, 0)
    axis = np.where(z > np.maximum(x, y), 2, axis)
    negative = np.take_along_axis(d, axis[:, None], axis=1)[:, 0] < 0.0
    return 2 * axis + negative
