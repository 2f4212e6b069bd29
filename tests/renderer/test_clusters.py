"""Back faces culled a cluster at a time (renderer/clusters.py): never a face the
rasterizer's own face-by-face culling keeps, and renders bit for bit the same; the
vertices' clipping test passed for the whole mesh only where each vertex passes it."""

from __future__ import annotations

import numpy as np
import pytest

from meshlight.assembly import prepare_mesh, render
from meshlight.camera import CameraMatrices, look_at, perspective, transform_rows
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer import clusters, raster
from meshlight.renderer.clip import guard_band
from meshlight.renderer.clusters import CLUSTER, _back, _clusters, _inside, cluster_frame
from meshlight.renderer.context import Renderer
from meshlight.scene import Scene


@pytest.fixture(autouse=True)
def _small_meshes_clustered(monkeypatch):
    # (renders take the clusters from MIN_FACES faces; these tests hold them right on
    # meshes of a few thousand, which are fast to make)
    monkeypatch.setattr(clusters, "MIN_FACES", 2 * CLUSTER)


def _meshes():
    """A fine sphere, the same with its vertices jittered (folds, faces of any
    orientation in a cluster), and a flattened one (faces seen nearly edge-on)."""
    base = sphere("icosahedron", level=4)
    rng = np.random.default_rng(3)
    jitter = base.vertices + rng.normal(scale=0.02, size=base.vertices.shape)
    flat = base.vertices * np.array([1.0, 1.0, 0.02])
    return [(v, np.asarray(base.faces, dtype=np.int64)) for v in (base.vertices, jitter, flat)]


def front_candidates(V, F, M, W, H):
    """``cluster_frame``'s maybe_front with culling (None where it gives no frame)."""
    frame = cluster_frame(V, F, M, W, H, True)
    return None if frame is None else frame.maybe_front


def _kept_faces(V, F, M, W, H):
    """The faces the rasterizer keeps face by face (window area > 0), or None where it
    clips (then clusters are not used)."""
    rd = Renderer()
    clip = transform_rows(M, V.T, 4, finite=True).T
    cs = raster._corners(clip, F, W, H, rd.empty)
    if cs.face is not None:
        return None
    return raster._kept(cs, True, rd, False)[0]


def _random_view(rng, distance, sizes, fovy, near=None):
    """(M (4, 4), W, H): a random camera at a distance in ``distance`` (low, high) from the
    origin looking near it, a raster of sides in ``sizes``, a field of view in ``fovy``;
    near and far planes 0.01 and 100, or near in ``near`` and far 10 x near."""
    d = rng.normal(size=3)
    eye = d / np.linalg.norm(d) * rng.uniform(*distance)
    W, H = (int(s) for s in rng.integers(*sizes, size=2))
    view = look_at(eye, rng.normal(scale=0.5, size=3), (0.0, 1.0, 0.0))
    n = 0.01 if near is None else float(rng.uniform(*near))
    far = 100.0 if near is None else 10.0 * n
    return perspective(float(rng.uniform(*fovy)), W / H, n, far) @ view, W, H


@pytest.mark.parametrize("which", [0, 1, 2])
def test_culled_clusters_hold_no_face_the_rasterizer_keeps(which):
    V, F = _meshes()[which]
    cl = _clusters(V, F)
    rng = np.random.default_rng(11 + which)
    culled = checked = 0
    for _ in range(60):
        M, W, H = _random_view(rng, (1.05, 30.0), (8, 2048), (5.0, 150.0))
        kept = _kept_faces(V, F, M, W, H)
        if kept is None:
            continue
        back = np.repeat(_back(cl, M, W, H), CLUSTER)[: len(F)]
        assert not back[kept].any()  # no kept face in a culled cluster
        culled += int(back.sum())
        checked += 1
    assert checked >= 20 and culled > 0


def test_renders_use_the_clusters_from_the_third_frame_the_same_bits():
    scene = Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": 5}},
            "image": {"width": 96, "height": 80},
            "render": {"shading": "gouraud"},
        }
    )
    mesh = prepare_mesh(scene)
    first = render(scene, mesh)  # frames 1 and 2 cull face by face, 3 and 4 by cluster first
    for _ in range(3):
        image = render(scene, mesh)
        assert np.array_equal(image.rgb, first.rgb) and np.array_equal(image.mask, first.mask)
    c = CameraMatrices.from_camera(scene.camera, 96, 80)
    maybe = front_candidates(mesh.vertices, mesh.faces, c.projection @ c.view, 96, 80)
    assert maybe is not None and 0 < len(maybe) < len(mesh.faces)  # (in use, culling)
    kept = _kept_faces(mesh.vertices, mesh.faces, c.projection @ c.view, 96, 80)
    assert np.isin(kept, maybe).all()
    # (and the vertices' clipping test skipped)
    assert cluster_frame(mesh.vertices, mesh.faces, c.projection @ c.view, 96, 80, True).inside


def test_unculled_renders_skip_the_clipping_test_from_the_third_frame_the_same_bits():
    scene = Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": 4}},
            "image": {"width": 64, "height": 48},
            "light_model": {"two_side": True},  # (no culling)
        }
    )
    mesh = prepare_mesh(scene)
    first = render(scene, mesh)
    for _ in range(3):
        image = render(scene, mesh)
        assert np.array_equal(image.rgb, first.rgb) and np.array_equal(image.mask, first.mask)
    c = CameraMatrices.from_camera(scene.camera, 64, 48)
    frame = cluster_frame(mesh.vertices, mesh.faces, c.projection @ c.view, 64, 48, False)
    assert frame.inside and frame.maybe_front is None


def test_no_clusters_for_arrays_that_may_change():
    V, F = _meshes()[0]
    M = perspective(40.0, 1.0, 0.1, 100.0) @ look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0))
    for _ in range(4):  # writeable arrays: never remembered, never culled by cluster
        assert front_candidates(V, F, M, 64, 64) is None
    m = Mesh(vertices=V, faces=F).frozen()
    got = [front_candidates(m.vertices, m.faces, M, 64, 64) for _ in range(3)]
    assert got[0] is None and got[1] is None and got[2] is not None


def test_no_per_frame_test_where_the_clusters_cannot_cull():
    # faces whose clusters' normals spread widely (here a rough surface) are not tested
    V, F = _meshes()[1]
    m = Mesh(vertices=V, faces=F).frozen()
    M = perspective(40.0, 1.0, 0.1, 100.0) @ look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0))
    assert not _clusters(m.vertices, m.faces).useful
    assert all(front_candidates(m.vertices, m.faces, M, 64, 64) is None for _ in range(4))


def test_clusters_are_kept_for_more_meshes_than_a_small_memo_holds():
    """Twenty frozen meshes rendered in turn: each one's clusters are made at its third frame
    and used from then on (a memo that forgot everything once it held 16 entries lost the
    frame counts, and no mesh reached its clusters)."""
    base = sphere("icosahedron", level=3)
    F = np.asarray(base.faces, dtype=np.int64)
    meshes = [Mesh(vertices=base.vertices * (1.0 + 0.01 * i), faces=F).frozen() for i in range(20)]
    M = perspective(40.0, 1.0, 0.1, 100.0) @ look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0))
    got = [[front_candidates(m.vertices, m.faces, M, 64, 64) for m in meshes] for _ in range(3)]
    assert all(c is None for c in got[0] + got[1])
    assert all(c is not None and 0 < len(c) < len(base.faces) for c in got[2])


def test_one_thread_makes_a_meshs_clusters_the_others_get_none_meanwhile(monkeypatch):
    """A thread at a mesh's third frame makes its clusters; a frame in another thread
    meanwhile gets no clusters (the frame counts were unlocked: it read the clusters before
    they were kept, an IndexError, or made them a second time), later frames get them."""
    import threading

    m = Mesh(*_meshes()[0]).frozen()
    M = perspective(40.0, 1.0, 0.1, 100.0) @ look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0))
    entered, release, made = threading.Event(), threading.Event(), []

    def slow_clusters(V, F):
        made.append(1)
        entered.set()
        assert release.wait(60)
        return _clusters(V, F)

    monkeypatch.setattr(clusters, "_clusters", slow_clusters)
    for _ in range(2):
        assert cluster_frame(m.vertices, m.faces, M, 64, 64, True) is None
    third = []
    worker = threading.Thread(
        target=lambda: third.append(cluster_frame(m.vertices, m.faces, M, 64, 64, True))
    )
    worker.start()
    try:
        assert entered.wait(60)
        assert cluster_frame(m.vertices, m.faces, M, 64, 64, True) is None  # (being made)
    finally:
        release.set()
        worker.join(60)
    later = cluster_frame(m.vertices, m.faces, M, 64, 64, True)
    assert made == [1] and third[0] is not None and later is not None
    assert np.array_equal(third[0].maybe_front, later.maybe_front)


@pytest.mark.parametrize("stop", [KeyboardInterrupt, MemoryError])
def test_a_making_of_clusters_that_raises_is_made_again_at_the_next_frame(monkeypatch, stop):
    """A frame whose making of the clusters was interrupted (Ctrl-C, MemoryError) left the
    mesh's frame count past the frame that makes them: it never had clusters again (renders
    right, never faster). Now the next frame makes them, and its image is the same bits."""
    scene = Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": 4}},
            "image": {"width": 64, "height": 48},
        }
    )
    mesh = prepare_mesh(scene)
    made = []

    def once(V, F):
        made.append(1)
        if len(made) == 1:
            raise stop
        return _clusters(V, F)

    monkeypatch.setattr(clusters, "_clusters", once)
    first = render(scene, mesh)
    render(scene, mesh)
    with pytest.raises(stop):
        render(scene, mesh)  # its third frame: the making raises in it
    for _ in range(2):
        image = render(scene, mesh)
        assert np.array_equal(image.rgb, first.rgb) and np.array_equal(image.mask, first.mask)
    assert made == [1, 1]  # made again at the next frame, and kept
    c = CameraMatrices.from_camera(scene.camera, 64, 48)
    maybe = front_candidates(mesh.vertices, mesh.faces, c.projection @ c.view, 64, 48)
    assert maybe is not None and 0 < len(maybe) < len(mesh.faces)


@pytest.mark.parametrize("which", [0, 1, 2])
def test_inside_only_where_every_vertex_passes_the_clipping_test(which):
    """Random views, from far off to across the mesh and beyond the far plane: where the
    spheres say nothing needs clipping, every vertex passes ``raster._window``'s test."""
    V, F = _meshes()[which]
    cl = _clusters(V, F)
    rng = np.random.default_rng(5 + which)
    said = failed = 0
    for _ in range(80):
        M, W, H = _random_view(rng, (0.5, 12.0), (1, 4096), (5.0, 170.0), near=(0.01, 2.0))
        clip = transform_rows(M, V.T, 4, finite=True)
        passes = raster._window(clip, W, H, guard_band(W, H)) is not None
        if _inside(cl, M, W, H):
            assert passes
            said += 1
        failed += not passes
    assert said >= 10 and failed >= 10


def test_a_vertex_no_face_uses_counts_as_the_others():
    """The rasterizer's window step tests every vertex, used or not, and so does the sphere:
    an unused vertex behind the eye means no inside, a harmless one keeps it."""
    V, F = _meshes()[0]
    M = perspective(40.0, 1.0, 0.1, 100.0) @ look_at((0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0))
    assert _inside(_clusters(V, F), M, 64, 64)
    lone = np.concatenate([V, [[0.0, 0.0, 50.0]]])  # behind the eye: needs clipping
    assert not _inside(_clusters(lone, F), M, 64, 64)
    harmless = np.concatenate([V, [[0.0, 0.0, 0.0]]])
    assert _inside(_clusters(harmless, F), M, 64, 64)


def test_no_clusters_below_min_faces(monkeypatch):
    # (below MIN_FACES the per-frame test would cost about what it saves)
    monkeypatch.setattr(clusters, "MIN_FACES", 1 << 15)
    base = sphere("icosahedron", level=4)
    m = Mesh(vertices=base.vertices, faces=np.asarray(base.faces, dtype=np.int64)).frozen()
    c = CameraMatrices.from_camera(Scene.from_dict({}).camera, 64, 64)
    M = c.projection @ c.view
    assert len(m.faces) < clusters.MIN_FACES
    assert all(cluster_frame(m.vertices, m.faces, M, 64, 64, True) is None for _ in range(4))
