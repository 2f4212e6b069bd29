"""Triangulated spheres: subdivided regular polyhedra and the latitude/longitude (UV) sphere.

``sphere(base, level=..., frequency=..., stacks=..., slices=..., radius=...)`` returns a
:class:`~meshlight.mesh.Mesh` centred at the origin with ``surface=Sphere(radius=r)``, faces
counter-clockwise seen from outside, every vertex at distance ``r`` from the centre (to
rounding), and no normals attached.

Bases ``"tetrahedron"``, ``"octahedron"``, ``"icosahedron"`` (V0, E0, F0 = 4, 6, 4 / 6, 12, 8 /
12, 30, 20), refined one of two ways:

- ``level=k``: the lecture's recursive 1 -> 4 midpoint subdivision, k times. Every edge's
  midpoint is made once and shared by both faces, and new points are pushed onto the sphere
  after every level (``computeHalfVertex``: (v1 + v2) r / |v1 + v2|). F = F0 4^k, E = E0 4^k,
  V = V0 + E0 (4^k - 1) / 3 (icosahedron: V = 10 4^k + 2). The same vertices as trimesh's
  ``icosphere(subdivisions=k)`` (the icosahedron base is the same), built faster: the face ->
  edge map is carried through the levels (an old edge splits into two child edges with known
  ids, a face adds three interior edges), so a level is pure index arithmetic.
- ``frequency=n``: every base edge cut into n segments, the points of each base face's
  barycentric grid projected onto the sphere (geodesic "class I" frequency n). F = F0 n^2,
  E = E0 n^2, V = V0 + E0 (n - 1) + F0 (n - 1)(n - 2) / 2; n = 2^k has the level-k counts
  (not the same points for k >= 2). Points on base edges and corners are made once, so
  neighbouring base faces share them exactly.

``"uv"``: ``stacks`` bands of latitude and ``slices`` of longitude, the lecture's
x = r cos(phi) cos(theta), y = r cos(phi) sin(theta), z = r sin(phi) (phi the latitude):
the poles are on the z axis, vertex 0 is the north pole (0, 0, r) and the last vertex the
south pole (0, 0, -r), with the rings from north to south between them (ring i at
phi = pi/2 - i pi / stacks, theta = 2 pi j / slices). Each pole is a single vertex with a
triangle fan, so no triangle is degenerate: V = slices (stacks - 1) + 2, F = 2 slices
(stacks - 1), E = 3 slices (stacks - 1).

Use ``predict_sphere`` for the counts and memory before building; ``sphere`` refuses meshes
of more than ``max_faces`` faces, or that would not fit in the memory available, with an
error that states the prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import MeshlightError
from ..memory import MAX_ELEMENTS, format_bytes, refuse_if_it_does_not_fit, show_int
from ..mesh import Mesh, Sphere
from ..vocabulary import SPHERE_BASES as BASES
from .scale import safe_exponent, scaled
from .topology import edge_map

_T = (1.0 + math.sqrt(5.0)) / 2.0
_POLYHEDRA = {
    # (unnormalised vertices, faces counter-clockwise seen from outside)
    "tetrahedron": (
        [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]],
        [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    ),
    "octahedron": (
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
        [[4, 0, 2], [4, 2, 1], [4, 1, 3], [4, 3, 0], [5, 2, 0], [5, 1, 2], [5, 3, 1], [5, 0, 3]],
    ),
    "icosahedron": (
        [
            [-1, _T, 0],
            [1, _T, 0],
            [-1, -_T, 0],
            [1, -_T, 0],
            [0, -1, _T],
            [0, 1, _T],
            [0, -1, -_T],
            [0, 1, -_T],
            [_T, 0, -1],
            [_T, 0, 1],
            [-_T, 0, -1],
            [-_T, 0, 1],
        ],  # fmt: skip
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ],  # fmt: skip
    ),
}
_BASE_COUNTS = {"tetrahedron": (4, 6, 4), "octahedron": (6, 12, 8), "icosahedron": (12, 30, 20)}
DEFAULT_MAX_FACES = 2**25


@dataclass(frozen=True)
class SpherePrediction:
    """Sizes of a sphere before it is built.

    ``V``, ``E``, ``F``: vertex, edge and face counts. ``bytes``: the peak memory of the
    construction, 24 V + 24 F + 16 E + 27 F: the output's float64 vertices and int64 faces
    plus, for the recursive build, the edge arrays and face -> edge ids and direction flags
    carried to the last level (an upper bound for every base and mode; the tests check it
    against the allocations traced while building).
    """

    V: int
    E: int
    F: int
    bytes: int

    def describe(self) -> str:
        return (
            f"{self.F:,} faces, {self.V:,} vertices, {self.E:,} edges, "
            f"about {format_bytes(self.bytes)} of memory"
        )


#: the least value of each count ``sphere`` takes (the command line refuses less by its flag)
MINIMUMS = {"level": 0, "frequency": 1, "stacks": 2, "slices": 3, "max_faces": 1}


def _check_int(name: str, value) -> int:
    minimum = MINIMUMS[name]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise MeshlightError(f"sphere: {name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise MeshlightError(f"sphere: {name} must be >= {minimum}, got {show_int(int(value))}")
    return int(value)


def _check_args(base, level, frequency, stacks, slices, radius):
    """Validate; return (base, level, frequency, stacks, slices, radius) normalised."""
    if base not in BASES:
        raise MeshlightError(f"sphere: unknown base {base!r}; choose one of {', '.join(BASES)}")
    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.integer, np.floating)):
        raise MeshlightError(f"sphere: radius must be a number > 0, got {radius!r}")
    if not (math.isfinite(radius) and radius > 0):
        raise MeshlightError(f"sphere: radius must be finite and > 0, got {radius}")
    if base == "uv":
        if level is not None or frequency is not None:
            raise MeshlightError(
                "sphere: the 'uv' base takes stacks and slices, not level or frequency"
            )
        stacks, slices = _check_int("stacks", stacks), _check_int("slices", slices)
        return base, None, None, stacks, slices, float(radius)
    if level is not None and frequency is not None:
        raise MeshlightError("sphere: give level or frequency, not both")
    if frequency is not None:
        return base, None, _check_int("frequency", frequency), None, None, float(radius)
    level = _check_int("level", 0 if level is None else level)
    return base, level, None, None, None, float(radius)


def _face_bits(base, level, frequency, stacks, slices) -> int:
    """An upper bound on log2 of the face count, from bit lengths alone (no big powers)."""
    if base == "uv":
        return 1 + slices.bit_length() + stacks.bit_length()
    F0 = _BASE_COUNTS[base][2]
    if frequency is None:
        return F0.bit_length() + 2 * level
    return F0.bit_length() + 2 * frequency.bit_length()


def _counts(base, level, frequency, stacks, slices) -> tuple[int, int, int]:
    if base == "uv":
        rings = slices * (stacks - 1)
        return rings + 2, 3 * rings, 2 * rings
    V0, E0, F0 = _BASE_COUNTS[base]
    if frequency is None:
        q = 4**level
        return V0 + E0 * (q - 1) // 3, E0 * q, F0 * q
    n = frequency
    return V0 + E0 * (n - 1) + F0 * (n - 1) * (n - 2) // 2, E0 * n * n, F0 * n * n


def predict_sphere(
    base: str,
    level: int | None = None,
    frequency: int | None = None,
    stacks: int = 16,
    slices: int = 32,
    radius: float = 1.0,
) -> SpherePrediction:
    """Counts and memory of ``sphere(...)`` with the same arguments, without building it.

    Raises MeshlightError at once (without forming the count) for a sphere of more than
    :data:`~meshlight.memory.MAX_ELEMENTS` (2**62) faces, which no machine could hold.
    """
    base, level, frequency, stacks, slices = _check_args(
        base, level, frequency, stacks, slices, radius
    )[:5]
    bits = _face_bits(base, level, frequency, stacks, slices)
    if (
        bits > MAX_ELEMENTS.bit_length()
        or _counts(base, level, frequency, stacks, slices)[2] > MAX_ELEMENTS
    ):
        raise MeshlightError(
            f"sphere: {base} with {_detail(level, frequency, stacks, slices)} would have more "
            f"than 2**62 = {MAX_ELEMENTS:,} faces, more than any machine can hold; ask for "
            "fewer faces"
        )
    V, E, F = _counts(base, level, frequency, stacks, slices)
    # V (n, 3) float64 + F (m, 3) int64 + edges (E, 2) int64 + face -> edge ids and flags
    return SpherePrediction(V=V, E=E, F=F, bytes=24 * V + 24 * F + 16 * E + 27 * F)


def sphere(
    base: str = "icosahedron",
    level: int | None = None,
    frequency: int | None = None,
    stacks: int = 16,
    slices: int = 32,
    radius: float = 1.0,
    max_faces: int = DEFAULT_MAX_FACES,
) -> Mesh:
    """A triangulated sphere of ``radius`` (scene units) centred at the origin (module doc).

    ``base`` "tetrahedron" | "octahedron" | "icosahedron" take ``level`` (recursive 1 -> 4
    subdivisions, >= 0) or ``frequency`` (edge segments, >= 1), not both; neither means the
    bare polyhedron (level 0). ``"uv"`` takes ``stacks`` (>= 2) and ``slices`` (>= 3).
    Raises MeshlightError for bad arguments and, before allocating anything, when the mesh
    would have more than ``max_faces`` faces or its predicted memory (``predict_sphere``)
    exceeds the memory available; the message states the prediction.

    Returns a Mesh: vertices (n, 3) float64, faces (m, 3) int64, ``surface=Sphere(radius)``,
    named like "icosahedron-L3", "octahedron-F5" or "uv-16x32" (stacks x slices).
    """
    base, level, frequency, stacks, slices, radius = _check_args(
        base, level, frequency, stacks, slices, radius
    )
    max_faces = _check_int("max_faces", max_faces)
    prediction = predict_sphere(base, level, frequency, stacks, slices, radius)
    what = f"sphere: {base} with {_detail(level, frequency, stacks, slices)}"
    refuse_too_big(what, prediction, max_faces)
    radius = float(radius)
    # a radius whose square over- or underflows is built at a safe power-of-two scale (exact)
    k = safe_exponent(np.array([radius]))
    safe_radius = float(scaled(radius, k))
    try:
        if base == "uv":
            V, F = _uv_sphere(stacks, slices, safe_radius)
            name = f"uv-{stacks}x{slices}"
        elif frequency is not None:
            V, F = _frequency_sphere(base, frequency, safe_radius)
            name = f"{base}-F{frequency}"
        else:
            V, F = _recursive_sphere(base, level, safe_radius)
            name = f"{base}-L{level}"
        V = scaled(V, -k)
    except MemoryError:
        raise MeshlightError(
            f"{what} ran out of memory building {prediction.describe()}; ask for fewer faces"
        ) from None
    return Mesh(vertices=V, faces=F, surface=Sphere(radius=radius), name=name)


def refuse_too_big(what: str, prediction: SpherePrediction, max_faces: int) -> None:
    """MeshlightError (stating the prediction) when a mesh ``what`` would have more than
    ``max_faces`` faces or would not fit in the memory available."""
    if prediction.F > max_faces:
        raise MeshlightError(
            f"{what} would have {prediction.describe()}: more than max_faces = {max_faces:,}; "
            "pass a larger max_faces= if you really want it (meshlight subdivide --max-faces)"
        )
    refuse_if_it_does_not_fit(prediction.bytes, f"{what} would have {prediction.describe()}")


def _detail(level, frequency, stacks, slices) -> str:
    if stacks is not None:
        return f"stacks={show_int(stacks)}, slices={show_int(slices)}"
    if frequency is not None:
        return f"frequency={show_int(frequency)}"
    return f"level={show_int(level)}"


def _to_sphere(P: np.ndarray, radius: float) -> np.ndarray:
    """Scale the rows of P (k, 3) to length ``radius``, in place (one fused float64 pass)."""
    scale = np.einsum("ij,ij->i", P, P)
    np.sqrt(scale, out=scale)
    np.divide(radius, scale, out=scale)
    P *= scale[:, None]
    return P


def _base(base: str, radius: float) -> tuple[np.ndarray, np.ndarray]:
    verts, faces = _POLYHEDRA[base]
    return _to_sphere(np.array(verts, dtype=np.float64), radius), np.array(faces, dtype=np.int64)


def _recursive_sphere(base: str, level: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The lecture's recursive subdivision, carrying the face -> edge map through the levels.

    State per level: faces F (m, 3), edges E (e, 2), face_edges FE (m, 3) (edge j of face f
    is FE[f, j]) and forward (m, 3) bool (face f runs along edge FE[f, j] from E[., 0] to
    E[., 1]). Edge e's midpoint becomes vertex nv + e. With ne old edges, the new edges are
    the child edges 2e = (E[e, 0], mid) and 2e + 1 = (mid, E[e, 1]), then face f's three
    interior edges 2 ne + 3f + (0, 1, 2) = (m0, m2), (m1, m0), (m2, m1), m_j the midpoint of
    edge j.
    Face f becomes faces 4f .. 4f + 3: (v0, m0, m2), (v1, m1, m0), (m0, m1, m2), (m1, v2, m2)
    (libigl's upsample order).
    """
    V0, F = _base(base, radius)
    V_total = _counts(base, level, None, None, None)[0]
    V = np.empty((V_total, 3))
    V[: len(V0)] = V0
    nv = len(V0)
    E, FE = edge_map(F)
    forward = F == E[FE, 0]
    for step in range(level):
        last = step == level - 1
        ne, m = len(E), len(F)
        _to_sphere(np.add(V[E[:, 0]], V[E[:, 1]], out=V[nv : nv + ne]), radius)
        mid = FE + nv  # (m, 3) vertex ids of the midpoints m0, m1, m2
        F_new = np.empty((m, 4, 3), dtype=np.int64)
        F_new[:, 0, 0], F_new[:, 0, 1], F_new[:, 0, 2] = F[:, 0], mid[:, 0], mid[:, 2]
        F_new[:, 1, 0], F_new[:, 1, 1], F_new[:, 1, 2] = F[:, 1], mid[:, 1], mid[:, 0]
        F_new[:, 2] = mid
        F_new[:, 3, 0], F_new[:, 3, 1], F_new[:, 3, 2] = mid[:, 1], F[:, 2], mid[:, 2]
        if not last:
            E, FE, forward = _split_edges(E, FE, forward, nv)
        F = F_new.reshape(4 * m, 3)
        nv += ne
    return V, F


def _split_edges(E, FE, forward, nv):
    """The next level's (E, FE, forward) from this level's, nv the vertex id of edge 0's
    midpoint (see ``_recursive_sphere``)."""
    ne, m = len(E), len(FE)
    mid = FE + nv
    E_new = np.empty((2 * ne + 3 * m, 2), dtype=np.int64)
    child = E_new[: 2 * ne].reshape(ne, 2, 2)
    child[:, 0, 0] = E[:, 0]
    child[:, 0, 1] = child[:, 1, 0] = np.arange(nv, nv + ne)
    child[:, 1, 1] = E[:, 1]
    inner = E_new[2 * ne :].reshape(m, 3, 2)
    inner[:, 0, 0], inner[:, 0, 1] = mid[:, 0], mid[:, 2]
    inner[:, 1, 0], inner[:, 1, 1] = mid[:, 1], mid[:, 0]
    inner[:, 2, 0], inner[:, 2, 1] = mid[:, 2], mid[:, 1]
    # child of edge j containing the face's start (v_j) / end (v_{j+1}) corner of that edge
    fwd = forward.astype(np.int64)
    start = 2 * FE + 1 - fwd
    end = 2 * FE + fwd
    interior = 2 * ne + 3 * np.arange(m)[:, None] + np.arange(3)  # (m, 3): I0, I1, I2
    FE_new = np.empty((m, 4, 3), dtype=np.int64)
    FE_new[:, 0, 0], FE_new[:, 0, 1], FE_new[:, 0, 2] = start[:, 0], interior[:, 0], end[:, 2]
    FE_new[:, 1, 0], FE_new[:, 1, 1], FE_new[:, 1, 2] = start[:, 1], interior[:, 1], end[:, 0]
    FE_new[:, 2] = interior[:, [1, 2, 0]]
    FE_new[:, 3, 0], FE_new[:, 3, 1], FE_new[:, 3, 2] = end[:, 1], start[:, 2], interior[:, 2]
    fw_new = np.empty((m, 4, 3), dtype=bool)
    fw_new[:, 0, 0], fw_new[:, 0, 1], fw_new[:, 0, 2] = forward[:, 0], True, forward[:, 2]
    fw_new[:, 1, 0], fw_new[:, 1, 1], fw_new[:, 1, 2] = forward[:, 1], True, forward[:, 0]
    fw_new[:, 2] = False
    fw_new[:, 3, 0], fw_new[:, 3, 1], fw_new[:, 3, 2] = forward[:, 1], forward[:, 2], True
    return E_new, FE_new.reshape(4 * m, 3), fw_new.reshape(4 * m, 3)


def _grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The barycentric grid of frequency n on one face (c0, c1, c2).

    Point (a, b), a, b >= 0, a + b <= n, is ((n - a - b) c0 + a c1 + b c2) / n. Returns
    ``(a (p,), b (p,), triangles (n^2, 3))`` over the p = (n + 1)(n + 2) / 2 points, the
    triangles counter-clockwise like the face: "up" (a, b), (a+1, b), (a, b+1) and "down"
    (a+1, b), (a+1, b+1), (a, b+1).
    """
    a, b = np.nonzero(np.add.outer(np.arange(n + 1), np.arange(n + 1)) <= n)
    local = np.full((n + 2, n + 2), -1, dtype=np.int64)
    local[a, b] = np.arange(len(a))
    ua, ub = np.nonzero(np.add.outer(np.arange(n), np.arange(n)) <= n - 1)
    da, db = np.nonzero(np.add.outer(np.arange(n), np.arange(n)) <= n - 2)
    up = np.stack([local[ua, ub], local[ua + 1, ub], local[ua, ub + 1]], axis=1)
    down = np.stack([local[da + 1, db], local[da + 1, db + 1], local[da, db + 1]], axis=1)
    return a, b, np.concatenate([up, down])


def _frequency_sphere(base: str, n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Frequency-n geodesic sphere (module doc). Vertex ids: the base vertices, then the
    n - 1 inner points of each base edge (lowest corner first), then each base face's inner
    grid points; every point is computed once, so shared points are shared exactly."""
    C, BF = _base(base, radius)
    BE, BFE = edge_map(BF)
    V0, E0, F0 = len(C), len(BE), len(BF)
    a, b, tri = _grid(n)
    c = n - a - b
    # global id of every grid point of every base face: (F0, p)
    gid = np.empty((F0, len(a)), dtype=np.int64)
    corner = (b == 0) & (c == 0), (c == 0) & (a == 0), (a == 0) & (b == 0)  # at c1, c2, c0
    for j, at in zip((1, 2, 0), corner, strict=True):
        gid[:, at] = BF[:, j : j + 1]
    # edge j of the face runs c_j -> c_{j+1}; its inner points, t steps from c_j
    on_edge = ((c == 0) & (a > 0) & (b > 0), (a == 0) & (b > 0) & (c > 0))
    on_edge = ((b == 0) & (a > 0) & (c > 0), *on_edge)
    steps = (a, b, c)  # along edge 0 (c0 -> c1) t = a, edge 1 (c1 -> c2) t = b, edge 2 t = c
    for j in range(3):
        t = steps[j][on_edge[j]]
        from_low = BF[:, j] == BE[BFE[:, j], 0]  # the face runs this edge low -> high
        k = np.where(from_low[:, None], t, n - t)  # steps from the edge's low corner
        gid[:, on_edge[j]] = V0 + BFE[:, j : j + 1] * (n - 1) + (k - 1)
    inner = (a > 0) & (b > 0) & (c > 0)
    n_inner = int(inner.sum())
    first_inner = V0 + E0 * (n - 1)
    gid[:, inner] = first_inner + np.arange(F0)[:, None] * n_inner + np.arange(n_inner)
    # positions, written in place: corners, edge points once per edge, inner points once per
    # face (each a small matrix product of grid weights and corner positions: no temporaries)
    V = np.empty((first_inner + F0 * n_inner, 3))
    V[:V0] = C
    k = np.arange(1, n) / n
    edge_w = np.stack([1 - k, k], axis=1)  # (n - 1, 2): weights of the low and high corner
    np.matmul(edge_w, C[BE], out=V[V0:first_inner].reshape(E0, n - 1, 3))
    face_w = np.stack([c[inner], a[inner], b[inner]], axis=1) / n  # (n_inner, 3): c0, c1, c2
    np.matmul(face_w, C[BF], out=V[first_inner:].reshape(F0, n_inner, 3))
    _to_sphere(V[V0:], radius)
    return V, gid[:, tri].reshape(-1, 3)


def _uv_sphere(stacks: int, slices: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Latitude/longitude sphere with one vertex per pole (module doc), written straight into
    the output arrays (no temporaries the size of the mesh)."""
    rings = stacks - 1
    n = slices * rings + 2
    phi = np.pi / 2 - np.arange(1, stacks) * (np.pi / stacks)  # ring latitudes, north first
    theta = np.arange(slices) * (2 * np.pi / slices)
    V = np.empty((n, 3))
    V[0], V[-1] = (0.0, 0.0, radius), (0.0, 0.0, -radius)
    grid = V[1:-1].reshape(rings, slices, 3)
    cp = radius * np.cos(phi)[:, None]
    np.multiply(cp, np.cos(theta), out=grid[:, :, 0])
    np.multiply(cp, np.sin(theta), out=grid[:, :, 1])
    grid[:, :, 2] = radius * np.sin(phi)[:, None]
    south = n - 1
    j = np.arange(slices)
    jn = (j + 1) % slices
    ring = 1 + np.arange(rings)[:, None] * slices  # first vertex id of each ring
    F = np.empty((2 * slices * rings, 3), dtype=np.int64)
    top, bottom = F[:slices], F[-slices:]
    top[:, 0], top[:, 1], top[:, 2] = 0, 1 + j, 1 + jn
    bottom[:, 0], bottom[:, 1], bottom[:, 2] = south, ring[-1] + jn, ring[-1] + j
    # each band between ring i and ring i + 1: quads (a, b, bn, an) split along a-bn, with
    # a, an on the upper ring and b, bn below them
    quads = F[slices:-slices].reshape(rings - 1, slices, 2, 3)
    a, an = ring[:-1] + j, ring[:-1] + jn
    quads[:, :, 0, 0] = quads[:, :, 1, 0] = a
    quads[:, :, 0, 1] = a + slices
    quads[:, :, 0, 2] = quads[:, :, 1, 1] = an + slices
    quads[:, :, 1, 2] = an
    return V, F
