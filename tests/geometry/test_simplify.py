import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest
import trimesh

from meshlight.data import scan_path
from meshlight.errors import MeshlightError
from meshlight.geometry import topology as topo
from meshlight.geometry.hausdorff import bbox_diagonal, hausdorff, normal_deviation_deg
from meshlight.geometry.normals import vertex_normals
from meshlight.geometry.simplify import BACKENDS, METHODS, check_input, simplify
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.vocabulary import SIMPLIFY_METHODS


def _sample(name: str) -> Mesh:
    t = trimesh.load(scan_path(name), force="mesh", process=False)
    return Mesh(t.vertices, t.faces, name=name)


@pytest.fixture(scope="module")
def ball() -> Mesh:
    return sphere("icosahedron", level=4)  # 5120 faces, closed, genus 0


@pytest.fixture(scope="module")
def cow() -> Mesh:
    return _sample("cow.obj")  # a real scan, 5804 faces


@pytest.fixture(scope="module")
def cup(ball) -> Mesh:
    """The level-4 sphere with its top cap cut off: one boundary loop, a disc (Euler 1)."""
    keep = (ball.vertices[ball.faces, 2] < 0.6).all(axis=1)
    V, F = ball.vertices, ball.faces[keep]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return Mesh(V[used], remap[F], name="cup")


def test_the_records_cover_the_vocabulary_and_name_their_packages():
    assert tuple(BACKENDS) == SIMPLIFY_METHODS == METHODS
    pyproject = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    project = pyproject["project"]
    declared = [*project["dependencies"], *sum(project["optional-dependencies"].values(), [])]
    for name, b in BACKENDS.items():
        assert b.name == name and b.installed(), name
        assert any(d.split(">")[0].split("=")[0].strip() == b.package for d in declared), b


def _tolerance(method: str, target: int) -> int:
    return BACKENDS[method].slack(target)  # as each record states it


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("target", [1000, 250])
def test_each_backend_hits_its_face_target(ball, method, target):
    r = simplify(ball, faces=target, method=method)
    assert r.requested_faces == target
    assert r.achieved_faces == r.mesh.n_faces
    assert abs(r.achieved_faces - target) <= _tolerance(method, target)
    if BACKENDS[method].never_above:
        assert r.achieved_faces <= target
    assert r.method == method and r.seconds >= 0.0
    # a closed genus-0 mesh stays closed genus 0 and every face is a real triangle
    assert topo.is_closed_manifold(r.mesh.faces)
    assert (r.euler_before, r.euler_after) == (2, 2)
    assert (r.boundary_loops_before, r.boundary_loops_after) == (0, 0)
    # normals recomputed on the result (area-weighted), not carried over
    np.testing.assert_allclose(
        r.mesh.normals, vertex_normals(r.mesh.vertices, r.mesh.faces, "area"), atol=1e-12
    )
    assert r.mesh.surface == ball.surface  # a simplified sphere still stands for the sphere


@pytest.mark.parametrize("method", METHODS)
def test_a_frozen_mesh_is_simplified_as_its_writeable_copy(ball, method):
    # a prepared mesh's arrays are read-only (Mesh.frozen); the 'fast' backend's bindings
    # refused them with a TypeError
    frozen = Mesh(ball.vertices.copy(), ball.faces.copy()).frozen()  # (ball's stay as they are)
    assert not frozen.vertices.flags.writeable and not frozen.faces.flags.writeable
    r, want = simplify(frozen, faces=1000, method=method), simplify(ball, faces=1000, method=method)
    assert np.array_equal(r.mesh.vertices, want.mesh.vertices)
    assert np.array_equal(r.mesh.faces, want.mesh.faces)


@pytest.mark.parametrize("method", METHODS)
def test_ratio_targets_the_cleaned_face_count(ball, method):
    r = simplify(ball, ratio=0.1, method=method)
    assert r.requested_faces == 512
    assert abs(r.achieved_faces - 512) <= _tolerance(method, 512)


def test_weld_and_zero_area_faces_are_removed_first(ball):
    # a triangle soup: every face with its own three vertices, plus a zero-area sliver
    # and a face repeating a vertex
    V = ball.vertices[ball.faces.ravel()]
    F = np.arange(len(V)).reshape(-1, 3)
    V = np.concatenate([V, [[3.0, 3.0, 3.0], [4.0, 3.0, 3.0], [5.0, 3.0, 3.0]]])
    F = np.concatenate([F, [[len(V) - 3, len(V) - 2, len(V) - 1], [0, 1, 1]]])
    soup = Mesh(V, F, name="soup")
    for method in METHODS:
        r = simplify(soup, faces=1000, method=method)
        assert r.input_faces == 5122
        assert r.dropped_faces == 2
        # 15360 corner copies of 2562 sphere vertices; the collinear three stay distinct
        assert r.welded_vertices == 3 * 5120 - 2562
        assert (r.euler_before, r.boundary_loops_before) == (2, 0)
        assert (r.euler_after, r.boundary_loops_after) == (2, 0)
        assert topo.is_closed_manifold(r.mesh.faces)


def test_euler_and_boundary_loops_reported_for_an_open_mesh(cup):
    loops = topo.boundary_loops(cup.faces)
    assert len(loops) == 1
    for method in METHODS:
        r = simplify(cup, ratio=0.3, method=method)
        assert r.boundary_loops_before == len(loops)
        assert r.euler_before == topo.euler_characteristic(cup.vertices, cup.faces) == 1
        assert r.boundary_loops_after == len(topo.boundary_loops(r.mesh.faces))
        assert r.euler_after == topo.euler_characteristic(r.mesh.vertices, r.mesh.faces)
    # meshlab keeps the topology: same Euler characteristic and boundary
    r = simplify(cup, ratio=0.3, method="meshlab")
    assert (r.euler_after, r.boundary_loops_after) == (1, 1)


@pytest.mark.parametrize("method", METHODS)
def test_pins_borders_is_what_the_backend_does(cup, method):
    loop = topo.boundary_loops(cup.faces)[0]
    before = {tuple(p) for p in cup.vertices[loop]}
    if not BACKENDS[method].pins_borders:
        with pytest.raises(MeshlightError, match=f"{method}.*cannot preserve borders.*cup"):
            simplify(cup, ratio=0.2, method=method, preserve_border=True)
        return
    r = simplify(cup, ratio=0.2, method=method, preserve_border=True)
    after_loops = topo.boundary_loops(r.mesh.faces)
    assert len(after_loops) == 1
    assert {tuple(p) for p in r.mesh.vertices[after_loops[0]]} == before
    # without the flag the backend moves the border (so the assertions above can fail)
    r = simplify(cup, ratio=0.2, method=method)
    loop = topo.boundary_loops(r.mesh.faces)[0]
    assert {tuple(p) for p in r.mesh.vertices[loop]} != before


@pytest.mark.parametrize("method", METHODS)
def test_needs_edge_manifold_is_what_the_backend_needs(ball, method):
    # a fin: one extra triangle on an existing edge makes that edge non-manifold
    a, b = ball.faces[0, 0], ball.faces[0, 1]
    V = np.concatenate([ball.vertices, [[0.0, 0.0, 3.0]]])
    F = np.concatenate([ball.faces, [[a, b, len(V) - 1]]])
    fin = Mesh(V, F, name="fin.ply")
    if BACKENDS[method].needs_edge_manifold:
        others = " or ".join(repr(m) for m in METHODS if not BACKENDS[m].needs_edge_manifold)
        with pytest.raises(MeshlightError) as err:
            simplify(fin, faces=1000, method=method)
        assert str(err.value) == (
            f"simplify: method {method!r} needs an edge-manifold mesh, but fin.ply has 1 edges "
            f"shared by more than two faces; repair it or use method={others}"
        )
    else:
        assert simplify(fin, faces=1000, method=method).achieved_faces <= 1020


@pytest.mark.parametrize("method", METHODS)
def test_needs_oriented_is_checked_before_the_backend_runs(ball, method, monkeypatch):
    # every 7th face flipped: closed and edge-manifold, but not consistently oriented
    F = ball.faces.copy()
    F[::7] = F[::7, ::-1]
    flipped = Mesh(ball.vertices, F, name="flipped")
    assert not topo.is_consistently_oriented(F) and topo.edge_face_counts(F)[1].max() == 2
    b = BACKENDS[method]
    if b.needs_oriented:
        # the backend must never see it (libigl's qslim runs away with memory on such input)
        def refuse(*args):
            raise AssertionError("the backend ran")

        monkeypatch.setitem(BACKENDS, method, dataclasses.replace(b, run=refuse))
        with pytest.raises(MeshlightError, match=f"{method}.*consistently oriented.*flipped"):
            simplify(flipped, faces=1000, method=method)
    else:
        r = simplify(flipped, faces=1000, method=method)
        assert abs(r.achieved_faces - 1000) <= b.slack(1000)
        assert topo.is_closed_manifold(r.mesh.faces) and r.euler_after == 2


def test_int32_indices_and_a_missing_package_are_refused_before_running(ball):
    huge = np.broadcast_to(np.zeros(3), (2**31, 3))  # 2**31 vertices in no memory
    for method, b in BACKENDS.items():
        if b.int32_indices:
            with pytest.raises(MeshlightError, match=f"too many for method '{method}'.*'fast'"):
                check_input(b, huge, ball.faces, "huge", False)
        else:
            check_input(b, huge, ball.faces, "huge", False)  # takes 64-bit indices
    gone = dataclasses.replace(BACKENDS["fast"], module="no_such_module", package="nope")
    with pytest.raises(MeshlightError, match=r"needs the Python package nope \(pip install nope"):
        check_input(gone, ball.vertices, ball.faces, "ball", False)


def test_a_new_backend_is_one_record(ball, monkeypatch):
    # every step of simplify goes through the record: a new one needs nothing else here
    def first_faces(V, F, target, preserve_border):
        return V, F[:target]

    record = dataclasses.replace(BACKENDS["fast"], name="prefix", run=first_faces)
    monkeypatch.setitem(BACKENDS, "prefix", record)
    r = simplify(ball, faces=100, method="prefix")
    assert (r.method, r.achieved_faces, r.requested_faces) == ("prefix", 100, 100)
    assert r.mesh.name == "icosahedron-L4-prefix-100"
    # the same 100 triangles (compacted: renumbered vertices)
    got = r.mesh.vertices[r.mesh.faces]
    np.testing.assert_array_equal(got, ball.vertices[ball.faces[:100]])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({}, "exactly one of faces"),
        ({"faces": 10, "ratio": 0.5}, "exactly one of faces"),
        ({"faces": 6000}, "more than the mesh's 5120 faces"),
        ({"faces": 0}, "positive integer"),
        ({"faces": 10.5}, "positive integer"),
        ({"ratio": 0.0}, r"ratio must lie in \(0, 1\]"),
        ({"ratio": float("nan")}, "ratio"),
        ({"faces": 10, "method": "qem"}, "method must be one of"),
    ],
)
def test_bad_targets_are_errors(ball, kwargs, match):
    with pytest.raises(MeshlightError, match=match):
        simplify(ball, **kwargs)


# --------------------------------------------------------------------------- Hausdorff


def _cube(half: float) -> Mesh:
    box = trimesh.creation.box(extents=(2 * half,) * 3)
    return Mesh(box.vertices, box.faces, name=f"cube{half}")


@pytest.mark.parametrize("method", ["igl", "meshlab"])
def test_hausdorff_of_a_mesh_with_itself_is_zero(ball, method):
    h = hausdorff(ball, ball, method=method, samples=5000)
    assert h.max == pytest.approx(0.0, abs=1e-6) and h.mean == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("method", ["igl", "meshlab"])
def test_hausdorff_against_a_scaled_cube_is_known(method):
    s = 1.25
    cube, scaled = _cube(1.0), _cube(s)
    h = hausdorff(scaled, cube, method=method, samples=20000)
    # every point of the unit cube's surface lies exactly s - 1 inside the scaled cube's
    assert h.backward_max == pytest.approx(s - 1, rel=1e-6)
    assert h.backward_mean == pytest.approx(s - 1, rel=1e-6)
    # the scaled cube's corners are farthest: (s - 1) sqrt(3) (vertices are sampled)
    assert h.forward_max == pytest.approx((s - 1) * np.sqrt(3), rel=1e-6)
    assert h.max == h.forward_max
    # mean over a face x = s, (y, z) uniform in [-s, s]^2 of sqrt((s-1)^2 + (|y|-1)_+^2 + ...)
    g = (np.arange(2000) + 0.5) / 2000 * s
    dy = np.maximum(g - 1, 0.0)
    exact = np.sqrt((s - 1) ** 2 + dy[:, None] ** 2 + dy[None, :] ** 2).mean()
    assert h.forward_mean == pytest.approx(exact, rel=0.02)
    assert h.diagonal == pytest.approx(2 * np.sqrt(3))
    assert h.max_pct == pytest.approx(100 * h.max / h.diagonal)


@pytest.mark.parametrize("method", ["igl", "meshlab"])
def test_hausdorff_ignores_vertices_no_face_uses(method):
    # scans carry them (pymeshlab's bone.ply: 359 of 1872); they are no part of the surface
    s = 1.25
    cube, scaled = _cube(1.0), _cube(s)
    stray = Mesh(np.concatenate([cube.vertices, [[9.0, 9.0, 9.0]]]), cube.faces, name="stray")
    h = hausdorff(scaled, stray, method=method, samples=20000)
    assert h.backward_max == pytest.approx(s - 1, rel=1e-6)
    assert h.forward_max == pytest.approx((s - 1) * np.sqrt(3), rel=1e-6)
    assert h.diagonal == pytest.approx(2 * np.sqrt(3))
    h = hausdorff(stray, scaled, method=method, samples=20000)
    assert h.forward_max == pytest.approx(s - 1, rel=1e-6)


def test_normal_deviation_ignores_vertices_no_face_uses(ball, recwarn):
    stray = Mesh(
        np.concatenate([ball.vertices, [[5.0, 0.0, 0.0]]]),
        ball.faces,
        normals=np.concatenate([ball.vertices, [[0.0, 1.0, 0.0]]]),  # exact, and a wild one
        name="stray",
    )
    dev = normal_deviation_deg(ball, stray)
    plain = normal_deviation_deg(ball, ball.with_normals(ball.vertices.copy()))
    assert dev == plain
    assert plain["max_deg"] < 10.0  # level 4 flat faces against the exact normals
    without = normal_deviation_deg(ball, Mesh(stray.vertices, stray.faces))  # area normals
    assert without["max_deg"] < 10.0 and not recwarn.list


def test_hausdorff_igl_and_meshlab_agree_within_sampling(cow):
    r = simplify(cow, ratio=0.1, method="meshlab").mesh
    a = hausdorff(r, cow, method="igl", samples=40000)
    b = hausdorff(r, cow, method="meshlab", samples=40000)
    assert a.max == pytest.approx(b.max, rel=0.1)
    assert a.mean == pytest.approx(b.mean, rel=0.05)
    assert a.diagonal == pytest.approx(bbox_diagonal(cow.vertices))


def test_normal_deviation_of_a_tilted_plane_is_the_tilt():
    i, j = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    V = np.stack([i.ravel() - 2.0, j.ravel() - 2.0, np.zeros(25)], axis=1) / 2.0
    a = (i[:-1, :-1] * 5 + j[:-1, :-1]).ravel()
    F = np.concatenate([np.stack([a, a + 5, a + 6], 1), np.stack([a, a + 6, a + 1], 1)])
    flat = Mesh(V, F, name="flat")
    same = normal_deviation_deg(flat, flat)
    assert same["max_deg"] == pytest.approx(0.0, abs=1e-6)
    t = np.radians(10.0)
    rot = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    tilted = Mesh(V @ rot.T, F, name="tilted")
    dev = normal_deviation_deg(tilted, flat)
    for key in ("mean_deg", "p99_deg", "max_deg"):
        assert dev[key] == pytest.approx(10.0, abs=1e-6)
