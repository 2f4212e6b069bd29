"""Combinatorics of triangle meshes: edges, boundaries, manifoldness, orientation, welding.

All functions take faces ``F`` as an (m, 3) integer array of vertex indices (``V``, when
needed, is (n, 3) float64) and are vectorised: sorting, ``np.unique``, ``np.bincount`` and
sparse graphs, no Python loop over faces or vertices.

The edge of a face between corners j and j + 1 (mod 3) is called edge j: a face's edges are
(v0 v1, v1 v2, v2 v0), in that order, everywhere in meshlight.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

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
    F = _faces(F)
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
        keys = keys[by_first]
        inverse = rank[inverse]
    n = max(n, 1)
    edges = np.stack([keys // n, keys % n], axis=1).astype(np.int64)
    return edges, inverse.reshape(-1, 3).astype(np.int64)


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


def boundary_half_edges(F) -> tuple[np.ndarray, np.ndarray]:
    """Directed boundary edges ``(start (b,), end (b,))`` as the faces traverse them.

    A boundary edge is an undirected edge used by exactly one face.
    """
    F = _faces(F)
    _, FE = edge_map(F)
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
    start, end = boundary_half_edges(F)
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
    if (F[:, 0] == F[:, 1]).any() or (F[:, 1] == F[:, 2]).any() or (F[:, 2] == F[:, 0]).any():
        return False
    _, FE = edge_map(F)
    count = np.bincount(FE.ravel())
    if (count != 2).any():
        return False
    # corners (3f + j) around the same vertex, joined across each shared edge: one
    # component per vertex iff every vertex is manifold
    h = np.argsort(FE.ravel(), kind="stable")
    h0, h1 = h[0::2], h[1::2]  # the two half-edges of every edge
    f0, j0, f1, j1 = h0 // 3, h0 % 3, h1 // 3, h1 % 3
    # half-edge 3f + j runs from corner j to corner j + 1 of face f
    c0a, c0b = 3 * f0 + j0, 3 * f0 + (j0 + 1) % 3
    c1a, c1b = 3 * f1 + j1, 3 * f1 + (j1 + 1) % 3
    same = F.ravel()[c0a] == F.ravel()[c1a]  # same direction: corners match a-a, b-b
    rows = np.concatenate([c0a, c0b])
    cols = np.concatenate([np.where(same, c1a, c1b), np.where(same, c1b, c1a)])
    m3 = 3 * len(F)
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(m3, m3))
    n_comp, _ = connected_components(graph, directed=False)
    return n_comp == len(np.unique(F))


def is_consistently_oriented(F) -> bool:
    """True when no directed edge is used twice and no edge by more than two faces, i.e.
    every interior edge appears once in each direction (boundary edges once)."""
    F = _faces(F)
    a, b = _half_edges(F)
    n = _n_ids(F)
    _, directed_count = np.unique(a * n + b, return_counts=True)
    if directed_count.size and directed_count.max() > 1:
        return False
    _, FE = edge_map(F)
    return not FE.size or np.bincount(FE.ravel()).max() <= 2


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
    pairs = cKDTree(V).query_pairs(tol, output_type="ndarray") if n else np.empty((0, 2), int)
    graph = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    # renumber clusters by their lowest vertex
    _, first = np.unique(label, return_index=True)
    by_first = np.argsort(first)
    rank = np.empty_like(by_first)
    rank[by_first] = np.arange(len(by_first))
    index_map = rank[label].astype(np.int64)
    return V[first[by_first]], index_map[F], index_map


def vertex_face_incidence(F, n: int) -> sp.csr_matrix:
    """(n, m) float64 CSR matrix with a 1 at (v, f) for every corner v of face f (a face
    repeating a vertex gets that entry summed)."""
    F = _faces(F)
    if F.size and F.max() >= n:
        raise MeshlightError(f"vertex_face_incidence: face index {F.max()} >= n = {n}")
    m = len(F)
    cols = np.repeat(np.arange(m), 3)
    return sp.csr_matrix((np.ones(3 * m), (F.ravel(), cols)), shape=(n, m))
