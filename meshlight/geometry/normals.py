"""Face and vertex normals: the lecture's average and its better-weighted relatives.

Shapes: ``V`` (n, 3) float64 positions, ``F`` (m, 3) int64 counter-clockwise faces; every
normal returned is (k, 3) float64 of unit length. The face normal is the unit vector of
``(v1 - v0) x (v2 - v0)``; a face of zero area has no direction and gets a zero row.

Vertex normal weightings (each the normalised sum of per-corner contributions over the
faces around a vertex):

- ``"uniform"``: the lecture's ``n = (n1 + ... + nk) / |n1 + ... + nk|`` of unit face normals.
- ``"area"``: unit face normals weighted by face area (the raw cross products summed).
- ``"angle"``: weighted by the face's interior angle at the vertex (Thurmer and Wuthrich 1998).
- ``"max"``: ``(e1 x e2) / (|e1|^2 |e2|^2)`` per corner, e1 and e2 the corner's two edges
  (Nelson Max 1999): exact for any mesh whose vertices lie on a sphere (as long as no face
  around the vertex is folded over, which can flip the sum).

``uniform``, ``area`` and ``angle`` match ``igl.per_vertex_normals`` with the same weighting.

Where averaging fails it says so. Zero-area faces contribute nothing (never NaN). A vertex
whose contributions cancel (``|sum| <= 1e-10 * sum of |contribution|``) or that has no face
of nonzero area takes the first usable of: the area-weighted normal (the uniform one when
``area`` was asked), the direction from the mesh centroid (mean of all vertices) to the
vertex, ``+z``; a :class:`NormalFallbackWarning` gives the counts. NaN or infinite
coordinates raise :class:`~meshlight.errors.MeshlightError`.

Normals are scale invariant. A mesh whose coordinates would overflow or underflow the cross
products (beyond about 1e60, or all below 1e-60, in magnitude) is computed scaled by a power
of two (:mod:`~meshlight.geometry.scale`, exact), so ``vertex_normals(V * 2**k, F)`` equals
``vertex_normals(V, F)`` bit for bit for any k that keeps V in float64's normal range: a mesh
1e300 across gets the normals of one 1 across. A face far smaller than the rest of the mesh
(its squared area below float64's range) keeps its direction and angles too: its edges are
rescaled on their own before the cross product (uniform and angle weightings; its area and
max weights are below float64's range relative to its neighbours', and count as zero).

All of it is vectorised: column-wise cross products, and the scatter from faces to vertices
is a sparse (m, n) corner incidence matrix applied transposed. :class:`VertexNormalOperator`
keeps that matrix and its work buffers for one topology, so normals after the vertices move
cost only the per-face arithmetic (in cache-sized tiles) and one sparse product.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from ..errors import MeshlightError, MeshlightWarning
from ..mesh import Mesh, as_mesh
from ..vocabulary import AVERAGED_WEIGHTINGS as WEIGHTINGS
from .scale import safe_exponent, scaled, sum_of_squares

CANCEL_TOLERANCE = 1e-10
"""A summed normal shorter than this fraction of the summed contribution lengths cancels."""


class NormalFallbackWarning(MeshlightWarning):
    """Some normals had no usable average and took a stated fallback.

    ``count``: how many normals fell back; ``fallbacks``: {fallback name: count}.
    """

    def __init__(self, message: str, count: int, fallbacks: dict[str, int]):
        super().__init__(message)
        self.count = count
        self.fallbacks = fallbacks


# ----------------------------------------------------------------------------- validation


def _check_weighting(weighting: str) -> str:
    if weighting not in WEIGHTINGS:
        raise MeshlightError(
            f"unknown vertex-normal weighting {weighting!r}; use one of {', '.join(WEIGHTINGS)}"
        )
    return weighting


def _check_vertices(V, n: int | None = None) -> tuple[np.ndarray, int]:
    """V as a contiguous (n, 3) float64 array of finite numbers, and the exponent k that
    scales it safely (:func:`~meshlight.geometry.scale.safe_exponent`), from one pass."""
    V = np.ascontiguousarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshlightError(f"vertices must have shape (n, 3), got {V.shape}")
    if n is not None and len(V) != n:
        raise MeshlightError(f"expected {n} vertices for this topology, got {len(V)}")
    # one pass: NaN and inf survive a sum of squares (which can also overflow on its own)
    sum_sq = sum_of_squares(V)
    if not np.isfinite(sum_sq) and not np.isfinite(V).all():
        bad = np.flatnonzero(~np.isfinite(V).all(axis=1))
        raise MeshlightError(
            f"{len(bad)} vertices have NaN or infinite coordinates (first: vertex {bad[0]}); "
            "repair or drop them before computing normals"
        )
    return V, safe_exponent(V, sum_sq)


def _check_faces(F, n: int) -> np.ndarray:
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshlightError(f"faces must have shape (m, 3), got {F.shape}")
    if F.size and not np.issubdtype(F.dtype, np.integer):
        raise MeshlightError(f"faces must be integer vertex indices, got dtype {F.dtype}")
    F = np.ascontiguousarray(F, dtype=np.int64)
    if F.size and (F.min() < 0 or F.max() >= n):
        raise MeshlightError(
            f"face indices must lie in [0, {n - 1}] for {n} vertices, found [{F.min()}, {F.max()}]"
        )
    return F


# ------------------------------------------------------------------------ per-face geometry


TILE_FACES = 1 << 14
"""Faces per tile of the per-face arithmetic: one tile's temporaries stay in the CPU cache."""


def _tile_terms(coords, F0, F1, F2, weighting, X, lengths, s, buf) -> None:
    """Per-face terms of one tile of k faces, written into X (k, 3), lengths (k,), s (k, 3).

    ``coords``: the three (n,) coordinate columns; ``F0, F1, F2`` (k,) corner indices into
    them; ``buf`` (10, >= k) scratch. With c = (v1 - v0) x (v2 - v0): X = c / |c| and
    lengths = [|c| > 0] for "uniform" and "angle", X = c and lengths = |c| otherwise; s is
    the corner angle ("angle") or Max's 1 / (|e_a|^2 |e_b|^2) ("max"), untouched otherwise.
    """
    k = len(F0)
    ux, uy, uz, wx, wy, wz, cx, cy, cz, tmp = buf[:, :k]
    for coord, u, w in zip(coords, (ux, uy, uz), (wx, wy, wz), strict=True):
        # the faces were checked to lie in range, so "clip" never changes an index; it spares
        # the buffered copy that np.take makes into ``out`` in its default "raise" mode
        np.take(coord, F0, out=tmp, mode="clip")
        np.take(coord, F1, out=u, mode="clip")
        np.take(coord, F2, out=w, mode="clip")
        u -= tmp
        w -= tmp
    for c, (a, b, p, q) in zip(
        (cx, cy, cz), ((uy, wz, uz, wy), (uz, wx, ux, wz), (ux, wy, uy, wx)), strict=True
    ):
        np.multiply(a, b, out=c)
        np.multiply(p, q, out=tmp)
        c -= tmp
    length = lengths if weighting in ("area", "max") else np.empty(k)
    np.multiply(cx, cx, out=length)
    for c in (cy, cz):
        np.multiply(c, c, out=tmp)
        length += tmp
    np.sqrt(length, out=length)
    if weighting in ("uniform", "angle"):
        with np.errstate(divide="ignore", invalid="ignore"):
            for j, c in enumerate((cx, cy, cz)):
                np.divide(c, length, out=X[:, j])
        if length.min(initial=np.inf) > 0.0:
            lengths.fill(1.0)
        else:  # zero-area faces: 0 / 0 above, a zero row here, unless only the squares underflowed
            lost = np.flatnonzero(length == 0.0)
            X[lost] = 0.0
            rescued = _rescue(lost, (ux, uy, uz), (wx, wy, wz), X, None)
            np.greater(length, 0.0, out=lengths)
            lengths[rescued] = 1.0
    else:
        for j, c in enumerate((cx, cy, cz)):
            X[:, j] = c
    if weighting in ("angle", "max"):
        uu = ux * ux + uy * uy + uz * uz
        ww = wx * wx + wy * wy + wz * wz
        uw = ux * wx + uy * wy + uz * wz
        if weighting == "angle":
            # interior angles at corners 0, 1, 2: atan2(|e_a x e_b|, e_a . e_b), |e_a x e_b| = |c|
            dots = np.stack([uw, uu - uw, ww - uw], axis=1)
            np.arctan2(length[:, None], dots, out=s)
            if length.min(initial=np.inf) == 0.0:  # the angles of faces rescued above
                _rescue(np.flatnonzero(length == 0.0), (ux, uy, uz), (wx, wy, wz), X, s)
        else:
            dd = uu + ww - 2.0 * uw  # |v2 - v1|^2
            prod = np.stack([uu * ww, uu * dd, ww * dd], axis=1)
            s.fill(0.0)
            np.divide(1.0, prod, out=s, where=prod > 0)


def _rescue(faces, u, w, X, s) -> np.ndarray:
    """Directions (and angles) of the ``faces`` (k,) of a tile whose cross product came out
    zero, from their edges u, w (three (tile,) columns each) rescaled per face by a power of
    two (the largest edge component to [0.5, 1)): a face whose area only underflowed gets its
    unit normal in X (tile, 3) and, if ``s`` (tile, 3) is given, its corner angles there.
    Returns the faces (subset of ``faces``) that turned out to have a direction."""
    if len(faces) == 0:
        return faces
    U = np.stack([c[faces] for c in u], axis=1)
    W = np.stack([c[faces] for c in w], axis=1)
    biggest = np.maximum(np.abs(U).max(axis=1), np.abs(W).max(axis=1))
    keep = biggest > 0.0
    faces, U, W, biggest = faces[keep], U[keep], W[keep], biggest[keep]
    k = -np.frexp(biggest)[1][:, None]
    U, W = np.ldexp(U, k), np.ldexp(W, k)
    C = np.cross(U, W)
    length = np.sqrt(np.einsum("ij,ij->i", C, C))
    found = length > 0.0
    faces, U, W, C, length = faces[found], U[found], W[found], C[found], length[found]
    X[faces] = C / length[:, None]
    if s is not None:
        uu, ww, uw = (np.einsum("ij,ij->i", a, b) for a, b in ((U, U), (W, W), (U, W)))
        s[faces] = np.arctan2(length[:, None], np.stack([uw, uu - uw, ww - uw], axis=1))
    return faces


def _face_terms(coords, columns, weighting: str, out=None):
    """Per-face terms of all faces, tile by tile: (X (m, 3), lengths (m,), s (m, 3) or None).

    A corner's contribution to its vertex is s * X, of length s * lengths (s None: 1).
    ``out``: optional reused buffers (X (m, 3), lengths (m,)).
    """
    m = len(columns[0])
    X, lengths = (np.empty((m, 3)), np.empty(m)) if out is None else out
    s = np.empty((m, 3)) if weighting in ("angle", "max") else None
    buf = np.empty((10, min(m, TILE_FACES)))
    for start in range(0, m, TILE_FACES):
        t = slice(start, start + TILE_FACES)
        F0, F1, F2 = (c[t] for c in columns)
        _tile_terms(
            coords, F0, F1, F2, weighting, X[t], lengths[t], None if s is None else s[t], buf
        )
    return X, lengths, s


def _coords(V: np.ndarray, k: int = 0) -> tuple[np.ndarray, ...]:
    """The three contiguous (n,) coordinate columns of V (n, 3), times 2**k."""
    return tuple(np.ascontiguousarray(scaled(c, k)) for c in V.T)


def _columns(F: np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.ascontiguousarray(c) for c in F.T)


def face_normals(V, F) -> np.ndarray:
    """(m, 3) unit face normals of ``V`` (n, 3), ``F`` (m, 3); zero rows for zero-area faces."""
    V, k = _check_vertices(V)
    F = _check_faces(F, len(V))
    return _face_terms(_coords(V, k), _columns(F), "uniform")[0]


def face_areas(V, F) -> np.ndarray:
    """(m,) float64 triangle areas of ``V`` (n, 3), ``F`` (m, 3), in squared scene units.

    Computed at a safe scale and scaled back, so an area is inf only where it exceeds the
    float64 range (about 1.8e308: a mesh more than about 1e154 across) and 0 only where it is
    below it (or the face is degenerate)."""
    V, k = _check_vertices(V)
    F = _check_faces(F, len(V))
    return scaled(0.5 * _face_terms(_coords(V, k), _columns(F), "area")[1], -2 * k)


def corner_angles(V, F) -> np.ndarray:
    """(m, 3) float64 interior angles in radians at corners 0, 1, 2 of every face (0 or pi
    at the corners of a zero-area face, 0 where an edge has zero length)."""
    V, k = _check_vertices(V)
    F = _check_faces(F, len(V))
    return _face_terms(_coords(V, k), _columns(F), "angle")[2]


# ----------------------------------------------------------------------- vertex normals


def _centroid_directions(V: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (k, 3) from the centroid of V to points (k, 3), and which are usable."""
    d = points - V.mean(axis=0)
    norm = np.linalg.norm(d, axis=1)
    scale = np.ptp(V, axis=0).max() if len(V) else 0.0
    ok = norm > 1e-12 * scale
    out = np.zeros_like(d)
    out[ok] = d[ok] / norm[ok, None]
    return out, ok


def _warn_fallback(what: str, total: int, counts: dict[str, int]) -> None:
    count = sum(counts.values())
    detail = ", ".join(f"{name} for {k}" for name, k in counts.items() if k)
    warnings.warn(
        NormalFallbackWarning(
            f"{what}: {count} of {total} normals had no usable average (their contributions "
            f"cancel or they have no face of nonzero area); fallback used: {detail}",
            count,
            counts,
        ),
        stacklevel=3,
    )


class VertexNormalOperator:
    """Vertex normals for one topology ``F`` (m, 3) on ``n_vertices`` vertices.

    Construction validates ``F`` and builds the (m, n) corner incidence once; call
    :meth:`normals` with new positions as often as they move. The operator keeps its work
    buffers ((m, 4) and (3, n) float64) between calls, so one operator must not be shared
    between threads.
    """

    def __init__(self, F, n_vertices: int):
        self.n_vertices = int(n_vertices)
        self.faces = _check_faces(F, self.n_vertices)
        m = len(self.faces)
        self._columns = _columns(self.faces)
        self._indices = self.faces.ravel()
        self._indptr = np.arange(0, 3 * m + 1, 3, dtype=np.int64)
        # row f holds face f's three corners; transposed it sums face values onto vertices
        self._incidence = sp.csr_matrix(
            (np.ones(3 * m), self._indices, self._indptr), shape=(m, self.n_vertices)
        )
        self._out = (np.empty((m, 3)), np.empty(m))
        self._coord_buffer = np.empty((3, self.n_vertices))
        self._valence = np.bincount(self._indices, minlength=self.n_vertices)

    def _weighted(self, s: np.ndarray | None) -> sp.csr_matrix:
        """The (m, n) corner incidence carrying per-corner weights s (m, 3) (None: ones)."""
        if s is None:
            return self._incidence
        shape = self._incidence.shape
        return sp.csr_matrix((s.ravel(), self._indices, self._indptr), shape=shape)

    def _sums(self, coords, weighting: str):
        """Summed contributions (n, 3), their norms (n,) and which vertices are usable."""
        X, lengths, s = _face_terms(coords, self._columns, weighting, self._out)
        A = self._weighted(s)
        sums = A.T @ X
        norm = np.sqrt(np.einsum("ij,ij->i", sums, sums))
        # cheap screen against a bound on the summed lengths, then the exact test
        biggest = (lengths if s is None else lengths * s.max(axis=1)).max(initial=0.0)
        suspect = np.flatnonzero(norm <= CANCEL_TOLERANCE * biggest * self._valence)
        ok = np.ones(len(norm), dtype=bool)
        if len(suspect):
            total = A[:, suspect].T @ lengths
            ok[suspect] = norm[suspect] > CANCEL_TOLERANCE * total
        return sums, norm, ok

    def normals(self, V, weighting: str = "uniform") -> np.ndarray:
        """(n, 3) unit vertex normals of positions ``V`` (n, 3) under ``weighting``."""
        _check_weighting(weighting)
        V, k = _check_vertices(V, self.n_vertices)
        if k == 0:
            np.copyto(self._coord_buffer, V.T)
        else:  # exact: the normals of V * 2**k are those of V
            np.ldexp(V.T, k, out=self._coord_buffer)
        coords = tuple(self._coord_buffer)
        sums, norm, ok = self._sums(coords, weighting)
        inv = np.zeros_like(norm)
        np.divide(1.0, norm, out=inv, where=ok)
        sums *= inv[:, None]
        if not ok.all():
            self._fall_back(self._coord_buffer.T, coords, weighting, sums, ~ok)
        return sums

    def _fall_back(self, V, coords, weighting, N, bad) -> None:
        """Fill the rows ``bad`` of N in place from the fallback chain and warn."""
        counts = {}
        second = "uniform" if weighting == "area" else "area"
        sums, norm, ok = self._sums(coords, second)
        idx = np.flatnonzero(bad & ok)
        N[idx] = sums[idx] / norm[idx, None]
        counts[f"the {second} normal"] = len(idx)
        idx = np.flatnonzero(bad & ~ok)
        d, ok = _centroid_directions(V, V[idx])
        N[idx[ok]] = d[ok]
        counts["the direction from the mesh centroid"] = int(ok.sum())
        N[idx[~ok]] = (0.0, 0.0, 1.0)
        counts["+z"] = int((~ok).sum())
        _warn_fallback(f"{weighting} vertex normals", self.n_vertices, counts)


def vertex_normals(V, F, weighting: str = "uniform") -> np.ndarray:
    """(n, 3) unit vertex normals of ``V`` (n, 3), ``F`` (m, 3) under ``weighting``
    ("uniform" | "area" | "angle" | "max"; see the module docstring for fallbacks)."""
    _check_weighting(weighting)
    V = _check_vertices(V)[0]
    return VertexNormalOperator(F, len(V)).normals(V, weighting)


# ------------------------------------------------------------------------ crease normals


def _check_crease(crease_angle_deg) -> float:
    try:
        angle = float(crease_angle_deg)
    except (TypeError, ValueError):
        angle = float("nan")
    if not (0.0 <= angle <= 180.0):
        raise MeshlightError(
            f"crease angle must be a number of degrees in [0, 180], got {crease_angle_deg!r}"
        )
    return angle


def _smooth_edge_links(F: np.ndarray, unit: np.ndarray, cos_limit: float) -> np.ndarray:
    """(k, 2) pairs of corner ids (3 f + j) to share a normal: for every edge used by exactly
    two faces whose unit normals meet at most at the crease angle, the two corners of each
    of its end vertices."""
    from .topology import edge_map

    _, FE = edge_map(F)
    flat = FE.ravel()
    count = np.bincount(flat)
    h = np.argsort(flat, kind="stable")
    first = np.concatenate([[0], np.cumsum(count)[:-1]])[count == 2]
    h0, h1 = h[first], h[first + 1]  # the two half-edges (3 f + j: corner j -> j + 1)
    f0, f1 = h0 // 3, h1 // 3
    smooth = np.einsum("ij,ij->i", unit[f0], unit[f1]) >= cos_limit - 1e-12
    h0, h1, f0, f1 = h0[smooth], h1[smooth], f0[smooth], f1[smooth]
    a0, b0 = h0, 3 * f0 + (h0 + 1) % 3
    a1, b1 = h1, 3 * f1 + (h1 + 1) % 3
    corners = F.ravel()
    same = corners[a0] == corners[a1]  # both faces run the edge the same way (misoriented)
    return np.stack([np.r_[a0, b0], np.r_[np.where(same, a1, b1), np.where(same, b1, a1)]], axis=1)


def crease_normals(
    V, F, crease_angle_deg: float, weighting: str = "uniform"
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex normals that do not average across creases.

    Faces meeting at an edge whose face normals differ by more than ``crease_angle_deg``
    (degrees, in [0, 180]) do not share a normal there: the vertex is split for shading,
    its position stays welded. Corners of a vertex are linked across each smooth edge
    (used by exactly two faces); each connected group of corners gets the ``weighting``
    average of its faces. A group with no usable average takes the vertex's smooth normal
    (see :func:`vertex_normals`), counted in a :class:`NormalFallbackWarning`.

    Returns ``(normals (k, 3) unit, normal_faces (m, 3) int64)``: corner j of face f uses
    ``normals[normal_faces[f, j]]``.
    """
    _check_weighting(weighting)
    limit = np.radians(_check_crease(crease_angle_deg))
    V, k = _check_vertices(V)
    F = _check_faces(F, len(V))
    m = len(F)
    if m == 0:
        return np.empty((0, 3)), np.empty((0, 3), dtype=np.int64)
    coords, columns = _coords(V, k), _columns(F)
    X, lengths, s = _face_terms(coords, columns, weighting)
    unit = X if weighting in ("uniform", "angle") else _face_terms(coords, columns, "uniform")[0]
    links = _smooth_edge_links(F, unit, float(np.cos(limit)))
    graph = sp.csr_matrix(
        (np.ones(len(links), dtype=np.int8), (links[:, 0], links[:, 1])), shape=(3 * m, 3 * m)
    )
    from scipy.sparse.csgraph import connected_components

    k, label = connected_components(graph, directed=False)
    weight = np.ones((m, 3)) if s is None else s
    face = np.repeat(np.arange(m), 3)
    w = weight.ravel()
    sums = np.stack([np.bincount(label, w * X[face, j], minlength=k) for j in range(3)], 1)
    total = np.bincount(label, w * lengths[face], minlength=k)
    norm = np.sqrt(np.einsum("ij,ij->i", sums, sums))
    ok = norm > CANCEL_TOLERANCE * total
    inv = np.zeros_like(norm)
    np.divide(1.0, norm, out=inv, where=ok)
    normals = sums * inv[:, None]
    if not ok.all():
        bad = np.flatnonzero(~ok)
        corner = np.zeros(k, dtype=np.int64)
        corner[label] = np.arange(3 * m)  # any corner of each group
        smooth = vertex_normals(V, F, weighting)
        normals[bad] = smooth[F.ravel()[corner[bad]]]
        _warn_fallback("crease normals", k, {"the smooth vertex normal": len(bad)})
    return normals, label.reshape(m, 3).astype(np.int64)


# ----------------------------------------------------------------------- on a Mesh


def compute_normals(mesh: Mesh, weighting: str, crease_angle_deg: float = 180.0) -> Mesh:
    """A copy of ``mesh`` carrying normals.

    ``weighting``: "uniform" | "area" | "angle" | "max" (averaged, per vertex; split at
    creases sharper than ``crease_angle_deg`` degrees when that is below 180), "exact"
    (the analytic normals of ``mesh.surface``, a sphere, ellipsoid or torus; per vertex,
    creases do not apply)
    or "file" (the mesh's own normals, as loaded, unchanged). mesh: a Mesh or a
    ``trimesh.Trimesh`` (``as_mesh``).
    """
    mesh = as_mesh(mesh)
    angle = _check_crease(crease_angle_deg)
    if weighting == "file":
        if mesh.normals is None:
            raise MeshlightError(
                f"{mesh.name}: normals = 'file' asks for the mesh file's normals, but the file "
                f"has no normals; use one of {', '.join(WEIGHTINGS)}"
            )
        return mesh
    if weighting == "exact":
        if mesh.surface is None:
            raise MeshlightError(
                f"{mesh.name}: normals = 'exact' needs a mesh with a known surface (a meshlight "
                f"sphere, ellipsoid or torus); for other meshes use one of {', '.join(WEIGHTINGS)}"
            )
        return mesh.with_normals(mesh.surface.normals_at(mesh.vertices))
    if weighting not in WEIGHTINGS:
        raise MeshlightError(
            f"{mesh.name}: unknown normals {weighting!r}; use one of "
            f"{', '.join(WEIGHTINGS)}, 'exact' or 'file'"
        )
    if angle >= 180.0:
        return mesh.with_normals(vertex_normals(mesh.vertices, mesh.faces, weighting))
    normals, normal_faces = crease_normals(mesh.vertices, mesh.faces, angle, weighting)
    return mesh.with_normals(normals, normal_faces)
