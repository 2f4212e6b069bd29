"""Back faces culled a cluster of faces at a time, before any per-face work (and the
vertices' clipping test made once for the whole mesh).

A prepared mesh's arrays are frozen, so what depends on them alone is made once: its faces
cut into clusters of ``CLUSTER`` consecutive faces (a fine mesh's faces are stored near
their neighbours: an icosphere's 64-face clusters have normal cones of 2.3 degrees), each
with a bounding sphere of its corners, a cone holding its unit normals, its smallest
|n| = |(p1 - p0) x (p2 - p0)| and its longest edge (``_Clusters``). Per frame
(``cluster_frame``) a cluster is left out of the rasterizer's per-face culling when
every one of its faces surely faces away, exactly as the rasterizer decides: its
fixed-point window area (``raster._kept``) is <= 0.

Why the test is safe. Let Q, t be the rows x, y, w of the clip matrix M (columns 0-2 and 3),
e = -Q^-1 t the eye (where x = y = w = 0). The real window coordinates X = sx x / w + ox,
Y = -sy y / w + oy (sx = W ONE / 2, sy = H ONE / 2 in fixed point) give the area the
rasterizer computes, before snapping, as A = sx sy det[r_0, r_1, r_2] / (w_0 w_1 w_2),
r_i = Q (p_i - e), that is A = sx sy det(Q) n . (p_0 - e) / (w_0 w_1 w_2). With
sigma = -sign(det Q), n . sigma (p_0 - e) >= |n|_min (|v| cos(theta + alpha) - r) for v =
sigma (c - e), the cone of half angle alpha about its axis at angle theta from v (theta,
alpha < 90 degrees), the corners within r of c. If that is positive, A <= -|det Q| |n|_min
(...) sx sy / w_max^3.
Snapping moves each coordinate by at most 1/2 + eta (eta: the rounding of the clip and
window arithmetic, bounded per cluster), which changes the area by at most
(1 + 2 eta)(|e_1|_1 + |e_2|_1) + 2 (1 + 2 eta)^2 for the edges e_1, e_2 from corner 0;
|X_1 - X_0| <= sx (|Q_x| + U |Q_w|) L / w_min for edges of length <= L and |x / w| <= U.
A cluster is culled when the first bound exceeds twice the second (a factor of 2 to
spare). w_min, w_max, U come from the bounding sphere (w_min > 0 required).

A sphere holding the whole mesh tells, per frame, whether every vertex surely lies where
the rasterizer needs no clipping (``_inside``: |z| <= w, |x|, |y| <= G w,
``raster._window``'s test): a linear function f = a . p + b of the clip coordinates (such
as w - z) varies by at most r |a| over a sphere of radius r, and its computed value differs
from the exact one by at most the rounding of the clip coordinates (eta_i = 1e-15 S_i,
S_i = |M_i|_1 reach + |t_i|, as above), at the vertices as at the centre; the test is then
not made per vertex.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from ..mesh import frozen
from .clip import guard_band
from .materials import IdentityMemo
from .planes import ONE

CLUSTER = 64  # faces per cluster
# faces from which a mesh has clusters: the per-frame test (``_back``, ``_inside``: some 40
# NumPy calls on arrays of the clusters, ~165 us at 20 clusters) costs about what it saves
# near 20 k faces (icosphere level 5 at 512^2: the same instructions with and without), more
# below (level 3, 1280 faces: 1.4 % of the frame's instructions, 3-4 % of its CPU time)
MIN_FACES = 1 << 15
_USEFUL = 0.25  # the share of clusters with cones under 60 degrees that makes them useful
_BUILD = 256  # clusters per block of ``_clusters`` (bounded temporaries)


@dataclass(frozen=True, eq=False)
class _Clusters:
    """Per cluster (c,): ``centre`` (3, c) and ``radius`` of a sphere holding its corners,
    ``axis`` (3, c) unit and ``cos_a``, ``sin_a`` the cosine and sine of the half angle of a
    cone holding its unit normals (cos_a <= 0: a cone of 90 degrees or wider; -1 for a
    cluster with a face of zero area), ``n_min`` the smallest |n| of its faces, ``edge``
    its longest edge; ``reach`` the largest |coordinate| of the mesh; ``faces`` the mesh's
    face count; ``useful``: at least ``_USEFUL`` of the clusters have cones under 60
    degrees (else the per-frame test is not worth its cost: faces stored in no spatial
    order, or a mesh too rough for its clusters); ``around``: ((x, y, z), r) a sphere
    holding every vertex (a vertex no face uses too: ``raster._window`` tests them all)."""

    centre: np.ndarray
    radius: np.ndarray
    axis: np.ndarray
    cos_a: np.ndarray
    sin_a: np.ndarray
    n_min: np.ndarray
    edge: np.ndarray
    reach: float
    faces: int
    useful: bool
    around: tuple[tuple[float, float, float], float]


def _clusters(vertices: np.ndarray, faces: np.ndarray) -> _Clusters:
    """The ``_Clusters`` of a mesh (vertices (n, 3) float64, faces (m, 3) int64, m > 0), a
    block of ``_BUILD`` clusters at a time, coordinate by coordinate ((k, CLUSTER) arrays
    of each corner's x, y, z: 0.2x the time of (k, CLUSTER, 3, 3) arrays and np.cross); the
    last cluster padded with copies of the last face."""
    m = len(faces)
    c = -(-m // CLUSTER)
    radius, cos_a, n_min, edge = (np.empty(c) for _ in range(4))
    centre, axis = np.empty((3, c)), np.empty((3, c))
    V = np.ascontiguousarray(vertices.T)  # (3, n)
    for c0 in range(0, c, _BUILD):
        c1 = min(c0 + _BUILD, c)
        rows = np.minimum(np.arange(c0 * CLUSTER, c1 * CLUSTER), m - 1)
        F = faces.take(rows, axis=0)
        # p[k][i]: corner k's coordinate i, (clusters, CLUSTER)
        p = [[V[i].take(F[:, k]).reshape(c1 - c0, CLUSTER) for i in range(3)] for k in range(3)]
        e1 = [p[1][i] - p[0][i] for i in range(3)]
        e2 = [p[2][i] - p[0][i] for i in range(3)]
        e3 = [p[2][i] - p[1][i] for i in range(3)]
        n = [
            e1[(i + 1) % 3] * e2[(i + 2) % 3] - e1[(i + 2) % 3] * e2[(i + 1) % 3] for i in range(3)
        ]
        length = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        inv = 1.0 / np.where(length > 0.0, length, 1.0)
        unit = [q * inv for q in n]
        mean = [q.sum(axis=1) for q in unit]
        size = np.maximum(np.sqrt(mean[0] ** 2 + mean[1] ** 2 + mean[2] ** 2), 1e-300)
        mean = [q / size for q in mean]
        cos = (unit[0] * mean[0][:, None] + unit[1] * mean[1][:, None]) + unit[2] * mean[2][:, None]
        cos = cos.min(axis=1)
        cos[(length <= 0.0).any(axis=1)] = -1.0
        mid = [
            0.5
            * (
                np.minimum(np.minimum(p[0][i], p[1][i]), p[2][i]).min(axis=1)
                + np.maximum(np.maximum(p[0][i], p[1][i]), p[2][i]).max(axis=1)
            )
            for i in range(3)
        ]
        far = np.zeros((c1 - c0, CLUSTER))
        for k in range(3):
            d = [p[k][i] - mid[i][:, None] for i in range(3)]
            np.maximum(far, d[0] * d[0] + d[1] * d[1] + d[2] * d[2], out=far)
        longest = np.maximum(
            np.maximum(sum(q * q for q in e1), sum(q * q for q in e2)), sum(q * q for q in e3)
        )
        radius[c0:c1] = np.sqrt(far.max(axis=1)) * (1.0 + 1e-9)
        cos_a[c0:c1] = np.clip(cos * (1.0 - 1e-9), -1.0, 1.0)  # (a little wider)
        n_min[c0:c1] = length.min(axis=1) * (1.0 - 1e-9)
        edge[c0:c1] = np.sqrt(longest.max(axis=1)) * (1.0 + 1e-9)
        for i in range(3):
            centre[i, c0:c1], axis[i, c0:c1] = mid[i], mean[i]
    reach = float(np.abs(vertices).max()) if len(vertices) else 0.0
    sin_a = np.sqrt(np.maximum(0.0, 1.0 - cos_a * cos_a)) * (1.0 + 1e-9)
    useful = bool(np.count_nonzero(cos_a > 0.5) >= _USEFUL * c)
    mid = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    far = float(np.sqrt((np.square(vertices - mid)).sum(axis=1).max())) * (1.0 + 1e-9)
    around = (tuple(float(q) for q in mid), far)
    return _Clusters(centre, radius, axis, cos_a, sin_a, n_min, edge, reach, m, useful, around)


def _back(cl: _Clusters, M: np.ndarray, width: int, height: int) -> np.ndarray:
    """(c,) bool: the clusters whose every face surely has a fixed-point window area <= 0
    under the clip matrix M (4, 4) in a width x height raster (see the module's docstring);
    none where the bounds do not hold (no eye: det Q = 0). On (c,) columns (0.3x the time
    of (c, 3) rows summed along their short axis)."""
    Q, t = M[[0, 1, 3], :3], M[[0, 1, 3], 3]
    det = float(np.linalg.det(Q))
    if not np.isfinite(det) or det == 0.0:
        return np.zeros(len(cl.radius), dtype=bool)
    eye = np.linalg.solve(Q, -t)
    sign = -1.0 if det > 0.0 else 1.0
    sx, sy = 0.5 * width * ONE, 0.5 * height * ONE
    G = guard_band(width, height)
    nx, ny, nw = np.sqrt((Q * Q).sum(axis=1))  # |Q_x|, |Q_y|, |Q_w|
    r = cl.radius
    c = cl.centre  # (3, c)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # v = sigma (c - e); cos_t |v| = axis . v, and |v| (cos_t cos_a - sin_t sin_a) - r
        # is a lower bound of n . sigma (p_0 - e) / |n| on the cluster
        v = [(c[i] - eye[i]) * sign for i in range(3)]
        vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        vl = np.sqrt(vv)
        dot = cl.axis[0] * v[0] + cl.axis[1] * v[1] + cl.axis[2] * v[2]  # |v| cos_t
        side = np.sqrt(np.maximum(vv - dot * dot, 0.0))  # |v| sin_t
        facing = dot * cl.cos_a - side * cl.sin_a - r
        x, y, w = (Q[i, 0] * c[0] + Q[i, 1] * c[1] + Q[i, 2] * c[2] + t[i] for i in range(3))
        w_min, w_max = w - r * nw, w + r * nw
        ux = np.minimum(G, (np.abs(x) + r * nx) / w_min)  # |x / w| <= ux on the cluster
        uy = np.minimum(G, (np.abs(y) + r * ny) / w_min)
        # eta: the clip coordinates' rounding (4 terms of |Q_ij p_j| <= |Q_i|_1 reach + |t_i|
        # with 1e-15 relative error, 4.4x the float64 bound) seen through x / w, and the
        # window arithmetic's (the coordinates stay below 2^26: 2^-20 is ample)
        S = np.abs(Q).sum(axis=1) * cl.reach + np.abs(t)
        eta = (sx * (S[0] + ux * S[2]) + sy * (S[1] + uy * S[2])) * 1e-15 / w_min + 2.0**-20
        spread = sx * (nx + ux * nw) + sy * (ny + uy * nw)  # per unit edge length
        snap = (1 + 2 * eta) * 2 * cl.edge * spread / w_min + 2 * (1 + 2 * eta) ** 2
        area = cl.n_min * facing * (abs(det) * sx * sy) / (w_max * w_max * w_max)
        # (dot > 0: theta < 90 degrees, and cos_a > 0 (alpha < 90): theta + alpha < 180,
        # where cos(theta + alpha) = cos_t cos_a - sin_t sin_a bounds the normals' cosines)
        return (cl.cos_a > 0.0) & (dot > 0.0) & (vl > 0.0) & (w_min > 0.0) & (area > 2.0 * snap)


def _inside(cl: _Clusters, M: np.ndarray, width: int, height: int) -> bool:
    """Whether every vertex's clip coordinates under M (4, 4), as ``transform_rows``
    computes them, surely pass ``raster._window``'s test for a width x height raster
    (|z| <= w, |x|, |y| <= G w < inf; see the module's docstring), the mesh's sphere
    ``around`` tested (in Python floats: about 10 us, where the per-vertex test is 5 of the
    window's 14 passes over the vertices: icosphere level 7 at 512 x 512 0.5 of its 1.2 ms,
    level 8 2.5 of 7 ms); False where M is not finite."""
    G = guard_band(width, height)
    x, y, z, w = M.tolist()
    S = [(abs(q[0]) + abs(q[1]) + abs(q[2])) * cl.reach + abs(q[3]) for q in (x, y, z, w)]
    if not (all(math.isfinite(e) for e in S) and S[3] * G * 2.0 < math.inf):  # (G w finite)
        return False
    (c0, c1, c2), r = cl.around
    # the six sides as linear functions k w + s q >= 0 at every vertex (w -+ z, G w -+ x,
    # G w -+ y: one function each, not bounds of z and of w apart, which lose that z and w
    # are nearly the same function); spare: the computed coordinates' rounding (eta_q + k
    # eta_w) with a factor of 4 for that of these sums
    for k, q, e in ((1.0, z, S[2]), (G, x, S[0]), (G, y, S[1])):
        for sign in (1.0, -1.0):
            a = [k * w[j] + sign * q[j] for j in range(4)]
            at = a[0] * c0 + a[1] * c1 + a[2] * c2 + a[3]
            if not at - r * math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) >= 4e-15 * (
                e + k * S[3]
            ):
                return False
    return True


@dataclass(frozen=True, eq=False)
class ClusterFrame:
    """What a mesh's clusters tell of one frame: ``maybe_front`` the faces (k,) intp,
    ascending, that may face the viewer (every other face's fixed-point window area is
    <= 0: ``raster.rasterize``'s maybe_front), or None (no cluster culled, or culling not
    asked); ``inside``: every vertex surely needs no clipping (``_inside``,
    ``raster.rasterize``'s inside)."""

    maybe_front: np.ndarray | None
    inside: bool


def cluster_frame(
    vertices: np.ndarray, faces: np.ndarray, M: np.ndarray, width: int, height: int, cull: bool
) -> ClusterFrame | None:
    """The ``ClusterFrame`` of the mesh (vertices (n, 3), faces (m, 3)) under the clip
    matrix M (4, 4) in a width x height raster, back faces culled if ``cull``. None: the
    mesh's arrays are not ``frozen``, it has fewer than ``MIN_FACES`` faces, or this is
    among its first ``_FRAMES_BEFORE`` frames (the clusters are made at the next; until
    they are, in another thread, None too)."""
    if len(faces) < max(MIN_FACES, 2 * CLUSTER) or not (frozen(vertices) and frozen(faces)):
        return None
    cl = _seen_clusters(vertices, faces)
    if cl is None:
        return None
    inside = _inside(cl, M, width, height)
    if not (cull and cl.useful):
        return ClusterFrame(None, inside)
    back = _back(cl, M, width, height)
    keep = np.flatnonzero(~back)
    if len(keep) == len(back):
        return ClusterFrame(None, inside)
    rows = (keep[:, None] * CLUSTER + np.arange(CLUSTER)).reshape(-1)
    # (the last cluster may be partial)
    return ClusterFrame(rows[: np.searchsorted(rows, cl.faces)], inside)


def _seen_clusters(vertices: np.ndarray, faces: np.ndarray) -> _Clusters | None:
    """The ``_Clusters`` of a frozen mesh from its frame ``_FRAMES_BEFORE`` + 1 on (its
    frames counted in ``_SEEN``), or None. The count is taken under ``_COUNTING``, so the
    one thread whose frame reaches it makes the clusters (outside the lock: a render of
    another mesh does not wait) and frames in other threads meanwhile get None; once made,
    they are read without the lock. (Unlocked, two threads at a mesh's third frame could
    both make them, or one read them before the other had kept them: an IndexError.) A
    making that raises (KeyboardInterrupt, MemoryError) raises in its frame and leaves the
    count one frame short, so the next frame makes them again."""
    seen = _SEEN.get(vertices, faces)  # [frames seen] or [frames seen, _Clusters]
    if seen is not None and len(seen) == 2:
        return seen[1]
    with _COUNTING:
        seen = _SEEN.get(vertices, faces)
        if seen is None:
            _SEEN.put(vertices, faces, [0])
            return None
        seen[0] += 1
        if seen[0] != _FRAMES_BEFORE:  # (before it; or after, the clusters being made)
            return None
    try:
        cl = _clusters(vertices, faces)
    except BaseException:
        with _COUNTING:
            seen[0] = _FRAMES_BEFORE - 1
        raise
    seen.append(cl)
    return cl


# (size 256: a memo forgets all once full, and with more than 16 meshes rendered in turn
# each one's frame count and clusters would be forgotten before they were used)
_SEEN = IdentityMemo(size=256, weak=True)  # frozen (vertices, faces) -> [frames seen, _Clusters]
# frames of a mesh rendered before its clusters are made (at 1.3 M faces they take ~0.14 s
# once and save ~5 ms a frame: a mesh rendered once or twice, as a study's, does not pay)
_FRAMES_BEFORE = 2
_COUNTING = threading.Lock()  # held while a mesh's frame is counted in ``_SEEN``
