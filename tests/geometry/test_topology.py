import numpy as np
import pytest
import scipy.sparse as sp

from meshlight.errors import MeshlightError
from meshlight.geometry import topology as topo

TETRA = np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])
# a unit square as two triangles, counter-clockwise seen from +z
SQUARE = np.array([[0, 1, 2], [0, 2, 3]])


def torus_faces(rings: int, sides: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(rings), np.arange(sides), indexing="ij")
    a = i * sides + j
    b = ((i + 1) % rings) * sides + j
    c = ((i + 1) % rings) * sides + (j + 1) % sides
    d = i * sides + (j + 1) % sides
    return np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)


def annulus_faces(sides: int) -> np.ndarray:
    """Inner ring 0..sides-1, outer ring sides..2 sides-1, counter-clockwise from +z."""
    j = np.arange(sides)
    jn = (j + 1) % sides
    inner, outer = j, sides + j
    return np.concatenate(
        [np.stack([inner, outer, sides + jn], 1), np.stack([inner, sides + jn, jn], 1)]
    )


def test_edges_sorted_pairs_hand_computed():
    np.testing.assert_array_equal(topo.edges(SQUARE), [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]])
    assert topo.edges(SQUARE).dtype == np.int64


def test_edge_map_sorted_and_first_appearance():
    E, FE = topo.edge_map(SQUARE)
    np.testing.assert_array_equal(FE, [[0, 3, 1], [1, 4, 2]])
    # face f's edge j joins F[f, j] and F[f, j + 1]
    for j in range(3):
        pairs = np.sort(np.stack([SQUARE[:, j], SQUARE[:, (j + 1) % 3]], 1), axis=1)
        np.testing.assert_array_equal(E[FE[:, j]], pairs)
    E1, FE1 = topo.edge_map(SQUARE, order="first")
    np.testing.assert_array_equal(E1, [[0, 1], [1, 2], [0, 2], [2, 3], [0, 3]])
    np.testing.assert_array_equal(FE1, [[0, 1, 2], [2, 3, 4]])
    with pytest.raises(MeshlightError, match="order"):
        topo.edge_map(SQUARE, order="random")


def test_euler_characteristic():
    assert topo.euler_characteristic(np.zeros((4, 3)), TETRA) == 2
    assert topo.euler_characteristic(4, SQUARE) == 1
    assert topo.euler_characteristic(6 * 5, torus_faces(6, 5)) == 0
    assert topo.euler_characteristic(16, annulus_faces(8)) == 0


def test_boundary_loops():
    assert topo.boundary_loops(TETRA) == []
    (loop,) = topo.boundary_loops(SQUARE)
    np.testing.assert_array_equal(loop, [0, 1, 2, 3])
    loops = topo.boundary_loops(annulus_faces(8))
    assert len(loops) == 2
    # inner loop runs clockwise seen from +z (the hole), outer counter-clockwise
    np.testing.assert_array_equal(loops[0], [0, 7, 6, 5, 4, 3, 2, 1])
    np.testing.assert_array_equal(loops[1], np.arange(8, 16))
    # two disjoint squares, the second shifted
    loops = topo.boundary_loops(np.concatenate([SQUARE + 4, SQUARE]))
    np.testing.assert_array_equal(loops[0], [0, 1, 2, 3])
    np.testing.assert_array_equal(loops[1], [4, 5, 6, 7])


def test_boundary_loops_rejects_non_manifold_boundary():
    bowtie = np.array([[0, 1, 2], [0, 3, 4]])
    with pytest.raises(MeshlightError, match="simple loops"):
        topo.boundary_loops(bowtie)


def test_is_closed_manifold():
    assert topo.is_closed_manifold(TETRA)
    assert topo.is_closed_manifold(torus_faces(6, 5))
    assert not topo.is_closed_manifold(SQUARE)
    assert not topo.is_closed_manifold(TETRA[:3])
    # two tetrahedra sharing only vertex 0: every edge has two faces, vertex 0 two fans
    assert not topo.is_closed_manifold(np.concatenate([TETRA, np.where(TETRA > 0, TETRA + 3, 0)]))
    # an edge with four faces: two tetrahedra glued along edge 0-1
    second = np.where(TETRA >= 2, TETRA + 2, TETRA)
    assert not topo.is_closed_manifold(np.concatenate([TETRA, second]))
    assert not topo.is_closed_manifold(np.array([[0, 0, 1], [0, 1, 0]]))
    assert not topo.is_closed_manifold(np.empty((0, 3), dtype=np.int64))


def test_is_consistently_oriented():
    assert topo.is_consistently_oriented(TETRA)
    assert topo.is_consistently_oriented(SQUARE)
    assert topo.is_consistently_oriented(torus_faces(4, 3))
    flipped = TETRA.copy()
    flipped[2] = flipped[2, ::-1]
    assert not topo.is_consistently_oriented(flipped)
    assert not topo.is_consistently_oriented(np.array([[0, 1, 2], [0, 1, 3]]))
    three_on_an_edge = np.array([[0, 1, 2], [1, 0, 3], [1, 0, 4]])
    assert not topo.is_consistently_oriented(three_on_an_edge)


def test_weld_merges_close_vertices_only():
    rng = np.random.default_rng(1)
    V = rng.random((10, 3))
    V2 = np.concatenate([V, V[[2, 5]] + 1e-9])
    F = np.array([[10, 11, 0], [1, 2, 5]])
    Vw, Fw, index_map = topo.weld(V2, F, tol=1e-6)
    np.testing.assert_array_equal(Vw, V)
    np.testing.assert_array_equal(index_map, [*range(10), 2, 5])
    np.testing.assert_array_equal(Fw, [[2, 5, 0], [1, 2, 5]])
    # exact duplicates only
    Vw, Fw, index_map = topo.weld(np.concatenate([V[[3]], V]), np.array([[0, 1, 4]]), tol=0.0)
    assert len(Vw) == 10
    np.testing.assert_array_equal(Fw, [[0, 1, 0]])
    np.testing.assert_array_equal(index_map[:5], [0, 1, 2, 3, 0])


def _tree_pairs(V, tol):
    from scipy.spatial import cKDTree

    return {tuple(p) for p in cKDTree(V).query_pairs(tol, output_type="ndarray").tolist()}


@pytest.mark.parametrize("case", ["welded", "split", "near-tol", "cluster", "coarse", "flat"])
def test_weld_finds_exactly_the_pairs_a_tree_over_all_points_finds(case):
    rng = np.random.default_rng(7)
    V, tol = rng.random((3000, 3)), 1e-9
    if case == "split":  # a mesh stored with split vertices: exact and near copies
        V = np.concatenate([V, V[:400], V[400:600] + 3e-10])
    elif case == "near-tol":  # copies just inside and just outside tol, along every axis
        d = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]) / np.array(
            [[1], [1], [1], [3**0.5]]
        )
        V = np.concatenate([V, V[:4] + 0.999 * tol * d, V[4:8] + 1.001 * tol * d])
    elif case == "cluster":  # chains of points a little under tol apart
        V = np.concatenate([V, V[0] + 0.9 * tol * np.arange(1, 6)[:, None] * [1, 0, 0]])
    elif case == "coarse":  # a tolerance that joins many points
        tol = 0.03
    elif case == "flat":  # every point in one plane, on a grid
        g = np.stack(np.meshgrid(np.arange(40), np.arange(40), [0.0]), -1).reshape(-1, 3)
        V = np.concatenate([g, g[:50]])
        tol = 0.0
    got = {tuple(sorted(p)) for p in topo._close_pairs(V, tol).tolist()}
    assert got == _tree_pairs(V, tol)
    Vw, Fw, index_map = topo.weld(V, np.array([[0, 1, 2]]), tol)
    assert len(Vw) == len(V) - (len(V) - len(np.unique(index_map)))
    np.testing.assert_array_equal(Vw, V[np.unique(index_map, return_index=True)[1]])


def test_edge_census_agrees_with_the_edge_face_counts():
    rng = np.random.default_rng(3)
    # 32-bit keys up to 65536 vertices (65536^2 > 2^32 - 1 takes 64-bit keys)
    wide = [rng.integers(0, n, (3000, 3)) for n in (65535, 65536, 70000)]
    for F in (SQUARE, rng.integers(0, 30, (200, 3)), np.empty((0, 3), int), TETRA, *wide):
        n_edges, boundary = topo.edge_census(F)
        assert boundary.dtype == np.int64
        E, counts = topo.edge_face_counts(F) if len(F) else (np.empty((0, 2), int), [])
        assert n_edges == len(E)
        np.testing.assert_array_equal(boundary, E[np.asarray(counts) == 1].reshape(-1, 2))


@pytest.mark.parametrize("tol", [-1.0, np.nan, np.inf])
def test_weld_rejects_bad_tolerance(tol):
    with pytest.raises(MeshlightError, match="tol"):
        topo.weld(np.zeros((3, 3)), np.array([[0, 1, 2]]), tol)


def test_weld_rejects_nan_vertices():
    V = np.zeros((3, 3))
    V[1, 2] = np.nan
    with pytest.raises(MeshlightError, match="NaN"):
        topo.weld(V, np.array([[0, 1, 2]]), 1e-9)


def test_vertex_face_incidence():
    A = topo.vertex_face_incidence(SQUARE, 5)
    assert isinstance(A, sp.csr_matrix) and A.shape == (5, 2)
    np.testing.assert_array_equal(A.toarray(), [[1, 1], [1, 0], [1, 1], [0, 1], [0, 0]])
    with pytest.raises(MeshlightError, match="n = 3"):
        topo.vertex_face_incidence(SQUARE, 3)


@pytest.mark.parametrize(
    "F, match",
    [
        (np.array([[0, 1]]), "shape"),
        (np.array([[0.0, 1, 2]]), "integer"),
        ([[0, -1, 2]], "negative"),
    ],
)
def test_bad_faces_are_errors(F, match):
    with pytest.raises(MeshlightError, match=match):
        topo.edges(F)


def bowtie_closed():
    """Two tetrahedra sharing only vertex 0: every edge has two faces, vertex 0 two fans."""
    return np.concatenate([TETRA, np.where(TETRA > 0, TETRA + 3, 0)])


@pytest.mark.parametrize(
    "F, closed, oriented, loops",
    [
        (TETRA, True, True, 0),
        (SQUARE, False, True, 1),
        (annulus_faces(8), False, True, 2),
        (torus_faces(6, 5), True, True, 0),
        (bowtie_closed(), False, True, 0),
        (np.array([[0, 1, 2], [0, 3, 4]]), False, True, None),  # open bow-tie
        (np.array([[0, 1, 2], [0, 1, 3]]), False, False, None),  # misoriented pair
        (np.concatenate([TETRA[:3], TETRA[3:, ::-1]]), True, False, 0),  # one face flipped
    ],
)
def test_summary_agrees_with_the_single_questions(F, closed, oriented, loops):
    s = topo.summary(F)
    assert (s.closed_manifold, s.oriented, s.boundary_loops) == (closed, oriented, loops)
    assert topo.is_closed_manifold(F) == closed
    assert topo.is_consistently_oriented(F) == oriented
    E, FE = topo.edge_map(F)
    np.testing.assert_array_equal(s.edges, E)
    np.testing.assert_array_equal(s.face_edges, FE)
    np.testing.assert_array_equal(s.edge_counts, topo.edge_face_counts(F)[1])


def test_a_triangle_and_its_reverse_is_a_closed_manifold_and_does_not_hang(within):
    # issue 10, item 1: the corner graph got the same link twice, and scipy's strong
    # components never returned on it (100% CPU forever)
    pillow = np.array([[0, 1, 2], [0, 2, 1]])
    with within(20):
        assert topo.is_closed_manifold(pillow)
        t = topo.summary(pillow)
    assert t.closed_manifold and t.oriented and t.boundary_loops == 0
    # glued to a second pillow at one vertex: every edge has two faces, vertex 0 two fans
    with within(20):
        assert not topo.is_closed_manifold(np.concatenate([pillow, [[0, 3, 4], [0, 4, 3]]]))
        assert topo.is_closed_manifold(np.concatenate([pillow, [[5, 3, 4], [5, 4, 3]]]))
