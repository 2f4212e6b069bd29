"""Combinatorics of triangle meshes: edges, boundaries, manifoldness, orientation, welding.

All functions take faces ``F`` as an (m, 3) integer array of vertex indices (``V``, when
needed, is (n, 3) float64) and are vectorised: sorting, ``np.unique``, ``np.bincount`` and
sparse graphs, no Python loop over faces or vertices.

The edge of a face between corners j and j + 1 (mod 3) is called edge j: a face's edges are
(v0 v1, v1 v2, v2 v0), in that order, everywhere in meshlight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import MeshlightError


def _faces(F) -> np.ndarray:
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshlightError(f"faces must have shape (m, 3), got {F.shape}")
    if F.size and not np.issubdtype(F.dtype, np.integer):
        raise MeshlightError(f"faces must be integer vertex indices, got dtype {F.dtype}")
    F = F.astype(np.int64, copy=False)
    if F.size and F.min() < 0:
        raise MeshlightError(f"faces contain a negative vertex index ({F.min()})")
    return F


def _half_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directed edges (3m,) start and end, in face-major order: half-edge 3f + j is edge j of f."""
    return F.ravel(), np.roll(F, -1, axis=1).ravel()


def _n_ids(F: np.ndarray) -> int:
    return int(F.max()) + 1 if F.size else 0


def edge_map(F, order: str = "sorted") -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges and, for every face, the ids of its three edges.

    Returns ``(edges, face_edges)``: ``edges`` (E, 2) int64 with ``edges[:, 0] < edges[:, 1]``
    and ``face_edges`` (m, 3) int64, ``face_edges[f, j]`` the row of ``edges`` holding edge j
    (v_j v_{j+1}) of face f.

    ``order="sorted"``: edges in lexicographic order (the order of :func:`edges`).
    ``order="first"``: edges numbered by first appearance, walking faces in order and each
    face's edges 0, 1, 2 (libigl's ``upsample`` / ``loop`` numbering of new vertices).
    """
    return _edge_map(_faces(F), order)[:2]


def _edge_map(F: np.ndarray, order: str = "sorted") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`edge_map` of checked faces, plus (E,) int64 the first half-edge (3 f + j) of
    each edge."""
    if order not in ("sorted", "first"):
        raise MeshlightError(f"edge_map: order must be 'sorted' or 'first', got {order!r}")
    a, b = _half_edges(F)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = _n_ids(F)
    keys, first, inverse = np.unique(lo * n + hi, return_index=True, return_inverse=True)
    if order == "first":
        by_first = np.argsort(first, kind="stable")
        rank = np.empty_like(by_first)
        rank[by_first] = np.arange(len(by_first))
        keys, first = keys[by_first], first[by_first]
        inverse = rank[inverse]
    n = max(n, 1)
    edges = np.stack([keys // n, keys % n], axis=1).astype(np.int64)
    return edges, inverse.reshape(-1, 3).astype(np.int64), first.astype(np.int64)


def edges(F) -> np.ndarray:
    """(E, 2) int64 unique undirected edges, each as a sorted pair, in lexicographic order."""
    return edge_map(F)[0]


def edge_face_counts(F) -> tuple[np.ndarray, np.ndarray]:
    """``(edges (E, 2), counts (E,))``: how many faces use each undirected edge (1 = boundary)."""
    E, FE = edge_map(F)
    return E, np.bincount(FE.ravel(), minlength=len(E))


def euler_characteristic(V, F) -> int:
    """V - E + F, counting every row of ``V`` (n, 3) (or ``V`` an int n) and unique edges."""
    n = V if isinstance(V, (int, np.integer)) else len(V)
    F = _faces(F)
    return int(n) - len(edges(F)) + len(F)


def edge_census(F) -> tuple[int, np.ndarray]:
    """``(E, boundary (b, 2))``: the number of unique undirected edges and the boundary edges
    (used by exactly one face) as sorted pairs, in lexicographic order.

    The counts of ``edge_face_counts`` without its inverse map: one sort of the 3m edge keys
    (a third of the time of ``np.unique`` with its index and inverse), for callers that only
    need E (Euler characteristic) and the boundary (its loops).
    """
    F = _faces(F)
    if not F.size:
        return 0, np.empty((0, 2), dtype=np.int64)
    n, m = _n_ids(F), len(F)
    # 32-bit keys where they fit (n^2 < 2^32, up to 65k vertices): the key arithmetic and
    # the sort move half the bytes (the sort 3.2 -> 1.5 ms for 246k edges), on contiguous
    # columns (no rolled copy of F); sorted, the same keys as face by face in int64
    small = n * n <= np.iinfo(np.uint32).max
    C = np.ascontiguousarray(F.T, dtype=np.uint32 if small else np.int64)  # (3, m)
    keys = np.empty(3 * m, dtype=C.dtype)
    for j, (p, q) in enumerate(((0, 1), (1, 2), (2, 0))):  # the three edges of every face
        edge = keys[j * m : (j + 1) * m]
        np.minimum(C[p], C[q], out=edge)
        edge *= n
        edge += np.maximum(C[p], C[q])
    keys.sort()
    start = np.empty(len(keys), dtype=bool)
    start[0] = True
    np.not_equal(keys[1:], keys[:-1], out=start[1:])
    first = np.flatnonzero(start)
    once = np.diff(first, append=len(keys)) == 1
    single = keys[first[once]].astype(np.int64)
    return len(first), np.stack([single // n, single % n], axis=1)


def boundary_half_edges(F) -> tuple[np.ndarray, np.ndarray]:
    """Directed boundary edges ``(start (b,), end (b,))`` as the faces traverse them.

    A boundary edge is an undirected edge used by exactly one face.
    """
    F = _faces(F)
    return _boundary_half_edges(F, _edge_map(F)[1])


def _boundary_half_edges(F: np.ndarray, FE: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    count = np.bincount(FE.ravel())
    on_boundary = count[FE.ravel()] == 1
    a, b = _half_edges(F)
    return a[on_boundary], b[on_boundary]


def boundary_loops(F) -> list[np.ndarray]:
    """Boundary loops as (k,) int64 vertex arrays, each in the faces' traversal direction.

    Each loop starts at its smallest vertex index; loops are sorted by that index. A closed
    mesh has none. Raises MeshlightError where the boundary is not a set of simple loops
    (a vertex with two outgoing boundary edges: non-manifold or inconsistently oriented).
    """
    F = _faces(F)
    return _boundary_loops(F, _edge_map(F)[1])


def _boundary_loops(F: np.ndarray, FE: np.ndarray) -> list[np.ndarray]:
    start, end = _boundary_half_edges(F, FE)
    if len(start) == 0:
        return []
    verts, inv = np.unique(np.concatenate([start, end]), return_inverse=True)
    s, e = inv[: len(start)], inv[len(start) :]
    k = len(verts)
    if len(start) != k or np.bincount(s, minlength=k).max() != 1:
        raise MeshlightError(
            "boundary_loops: the boundary is not a set of simple loops (some vertex has "
            "several outgoing boundary edges: a non-manifold or inconsistently oriented mesh)"
        )
    nxt = np.empty(k, dtype=np.int64)
    nxt[s] = e
    graph = sp.csr_matrix((np.ones(k), (s, e)), shape=(k, k))
    from scipy.sparse.csgraph import connected_components

    n_loops, label = connected_components(graph, directed=False)
    # root of each loop = its smallest vertex (verts is sorted, so the smallest local id)
    _, root = np.unique(label, return_index=True)
    size = np.bincount(label, minlength=n_loops)
    # steps from each vertex forward to its root, by pointer doubling over the cut cycles
    is_root = np.zeros(k, dtype=bool)
    is_root[root] = True
    jump = np.where(is_root, np.arange(k), nxt)
    dist = (~is_root).astype(np.int64)
    for _ in range(int(np.ceil(np.log2(max(size.max(), 2))))):
        dist = dist + dist[jump]
        jump = jump[jump]
    position = (size[label] - dist) % size[label]
    order = np.lexsort((position, root[label]))
    loops = verts[order]
    bounds = np.cumsum(size[np.argsort(root)])[:-1]
    return [loop.astype(np.int64) for loop in np.split(loops, bounds)]


def is_closed_manifold(F) -> bool:
    """True when every edge is used by exactly two faces and every referenced vertex has a
    single fan of faces around it (no bow-tie vertices), with no face repeating a vertex."""
    F = _faces(F)
    if len(F) == 0:
        return False
    _, FE, first = _edge_map(F)
    return _closed_manifold(F, FE, first)


def _closed_manifold(F: np.ndarray, FE: np.ndarray, first: np.ndarray) -> bool:
    if len(F) == 0:
        return False
    if (F[:, 0] == F[:, 1]).any() or (F[:, 1] == F[:, 2]).any() or (F[:, 2] == F[:, 0]).any():
        return False
    flat = FE.ravel()
    if (np.bincount(flat) != 2).any():
        return False
    # the two half-edges of every edge: its first one, and the rest of the sum of both ids
    h0 = first
    h1 = np.bincount(flat, weights=np.arange(len(flat), dtype=np.float64)).astype(np.int64) - h0
    # corners (3f + j) around the same vertex, joined across each shared edge: one
    # component per vertex iff every vertex is manifold
    f0, j0, f1, j1 = h0 // 3, h0 % 3, h1 // 3, h1 % 3
    # half-edge 3f + j runs from corner j to corner j + 1 of face f
    c0a, c0b = 3 * f0 + j0, 3 * f0 + (j0 + 1) % 3
    c1a, c1b = 3 * f1 + j1, 3 * f1 + (j1 + 1) % 3
    same = F.ravel()[c0a] == F.ravel()[c1a]  # same direction: corners match a-a, b-b
    # every corner has two links, across the edge leaving it (slot 0) and the edge arriving
    # (slot 1): a symmetric graph of degree 2, written straight into CSR form (float64, the
    # dtype csgraph works in; symmetric, so its strong components are its components and
    # scipy need not transpose it)
    m3 = 3 * len(F)
    links = np.empty((m3, 2), dtype=np.int64)
    links[c0a, 0] = np.where(same, c1a, c1b)
    links[c0b, 1] = np.where(same, c1b, c1a)
    links[c1a, 0] = np.where(same, c0a, c0b)
    links[c1b, 1] = np.where(same, c0b, c0a)
    # two faces sharing both edges at a corner (a triangle and its reverse) link it twice to
    # the same corner: scipy's strong components never finish on such a repeated entry, so
    # the second link becomes a loop onto the corner itself (the components are the same)
    twice = np.flatnonzero(links[:, 0] == links[:, 1])
    links[twice, 1] = twice
    indptr = np.arange(0, 2 * m3 + 1, 2, dtype=np.int64)
    graph = sp.csr_matrix((np.ones(2 * m3), links.ravel(), indptr), (m3, m3))
    from scipy.sparse.csgraph import connected_components

    n_comp, _ = connected_components(graph, directed=True, connection="strong")
    return n_comp == int(np.count_nonzero(np.bincount(F.ravel())))


def is_consistently_oriented(F) -> bool:
    """True when no directed edge is used twice and no edge by more than two faces, i.e.
    every interior edge appears once in each direction (boundary edges once)."""
    F = _faces(F)
    E, FE, _ = _edge_map(F)
    return _oriented(F, E, FE)


def _oriented(F: np.ndarray, E: np.ndarray, FE: np.ndarray) -> bool:
    # per undirected edge, at most one half-edge running low -> high and one high -> low
    flat = FE.ravel()
    forward = F.ravel() == E[flat, 0]
    forward &= F.ravel() != E[flat, 1]  # a loop edge (v, v) counts as running backward
    return bool(
        not flat.size
        or (np.bincount(flat[forward]).max(initial=0) <= 1)
        and (np.bincount(flat[~forward]).max(initial=0) <= 1)
    )


@dataclass(frozen=True)
class TopologySummary:
    """Everything :func:`summary` finds, from one edge map.

    ``edges`` (E, 2), ``face_edges`` (m, 3) as :func:`edge_map`; ``edge_counts`` (E,) faces
    per edge; ``closed_manifold``, ``oriented`` as :func:`is_closed_manifold` and
    :func:`is_consistently_oriented`; ``boundary_loops``: the number of loops of
    :func:`boundary_loops`, or None when the boundary is not a set of simple loops.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    edge_counts: np.ndarray
    closed_manifold: bool
    oriented: bool
    boundary_loops: int | None


def summary(F) -> TopologySummary:
    """The topology of faces ``F`` (m, 3) in one pass (one edge map for every question)."""
    F = _faces(F)
    E, FE, first = _edge_map(F)
    try:
        loops = len(_boundary_loops(F, FE))
    except MeshlightError:  # a boundary that is not a set of simple loops
        loops = None
    return TopologySummary(
        edges=E,
        face_edges=FE,
        edge_counts=np.bincount(FE.ravel(), minlength=len(E)),
        closed_manifold=_closed_manifold(F, FE, first),
        oriented=_oriented(F, E, FE),
        boundary_loops=loops,
    )


def weld(V, F, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge vertices closer than ``tol`` (scene units; clusters chain transitively).

    Returns ``(V_new (k, 3), F_new (m, 3), index_map (n,))``: each cluster keeps the position
    of its lowest-index vertex, clusters are numbered in order of that vertex, ``index_map``
    maps old vertex ids to new ones and ``F_new = index_map[F]``. Faces are kept even if
    welding makes them degenerate.
    """
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshlightError(f"weld: vertices must have shape (n, 3), got {V.shape}")
    if not np.isfinite(V).all():
        raise MeshlightError("weld: vertices contain NaN or infinite coordinates")
    if not (np.isfinite(tol) and tol >= 0):
        raise MeshlightError(f"weld: tol must be a finite distance >= 0, got {tol}")
    F = _faces(F)
    if F.size and F.max() >= len(V):
        raise MeshlightError(f"weld: face index {F.max()} out of range for {len(V)} vertices")
    n = len(V)
    pairs = _close_pairs(V, tol)
    if not len(pairs):  # nothing to weld: the identity (what the clusters below would give)
        return V, F.copy(), np.arange(n, dtype=np.int64)
    graph = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    from scipy.sparse.csgraph import connected_components

    _, label = connected_components(graph, directed=False)
    # renumber clusters by their lowest vertex
    _, first = np.unique(label, return_index=True)
    by_first = np.argsort(first)
    rank = np.empty_like(by_first)
    rank[by_first] = np.arange(len(by_first))
    index_map = rank[label].astype(np.int64)
    return V[first[by_first]], index_map[F], index_map


def _close_pairs(V: np.ndarray, tol: float) -> np.ndarray:
    """(p, 2) the pairs of rows of V (n, 3) at most ``tol`` apart (``cKDTree.query_pairs``).

    The tree goes only over the candidates: two points within tol are within tol along any
    unit direction u too, so only points whose projections V . u chain together by gaps of
    at most tol (plus the dot product's rounding) can pair; on a welded mesh there are few
    or none, and the tree (20-30 ms on 30k points) is skipped.
    """
    n = len(V)
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    u = np.array([0.5377, 0.8329, 0.1312])  # (a direction along no axis or diagonal)
    u /= np.linalg.norm(u)
    p = V[:, 0] * u[0] + V[:, 1] * u[1] + V[:, 2] * u[2]  # (not BLAS: its threads stall)
    order = np.argsort(p)  # (the order of ties changes neither the candidates nor the pairs)
    sp_ = p[order]
    slack = tol + 8 * np.finfo(float).eps * float(np.abs(V).max())
    near = np.diff(sp_) <= slack
    if not near.any():
        return np.empty((0, 2), dtype=np.int64)
    candidate = np.zeros(n, dtype=bool)
    candidate[1:] |= near
    candidate[:-1] |= near
    idx = order[candidate]
    from scipy.spatial import cKDTree

    local = cKDTree(V[idx]).query_pairs(tol, output_type="ndarray")
    return idx[local]


def vertex_face_incidence(F, n: int) -> sp.csr_matrix:
    """(n, m) float64 CSR matrix with a 1 at (v, f) for every corner v of face f (a face
    repeating a vertex gets that entry summed)."""
    F = _faces(F)
    if F.size and F.max() >= n:
        raise MeshlightError(f"vertex_face_incidence: face index {F.max()} >= n = {n}")
    m = len(F)
    cols = np.repeat(np.arange(m), 3)
    return sp.csr_matrix((np.ones(3 * m), (F.ravel(), cols)), shape=(n, m))
