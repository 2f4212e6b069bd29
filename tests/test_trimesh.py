"""trimesh in and out: ``Mesh.from_trimesh`` / ``Mesh.to_trimesh``, every public function
that takes a mesh taking a ``trimesh.Trimesh`` (the same answer as for the Mesh), the
normals checked against trimesh's own, and ``meshlight.render(mesh)`` framed automatically."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import meshlight
from meshlight.assembly import default_scene, fit_camera
from meshlight.camera import CameraMatrices
from meshlight.errors import MeshlightError
from meshlight.geometry.normals import compute_normals, vertex_normals
from meshlight.mesh import Mesh, as_mesh, colors_8bit


@pytest.fixture(scope="module")
def blob() -> Mesh:
    """An ellipsoid-like level-2 icosphere (uneven faces: the weightings disagree on it)."""
    m = meshlight.sphere("icosahedron", level=2)
    return Mesh(m.vertices * [1.0, 2.0, 0.5] + [0.3, -0.2, 0.1], m.faces, name="blob")


def _tm(mesh: Mesh) -> trimesh.Trimesh:
    return trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy(), process=False)


def test_round_trip_is_exact_and_nothing_is_merged(blob):
    with_normals = compute_normals(blob, "angle")
    t = with_normals.to_trimesh()
    assert isinstance(t, trimesh.Trimesh) and t.metadata["name"] == "blob"
    back = Mesh.from_trimesh(t)
    assert back.name == "blob"
    assert np.array_equal(back.vertices, blob.vertices) and np.array_equal(back.faces, blob.faces)
    assert np.array_equal(back.normals, with_normals.normals)
    # duplicated vertices stay duplicated both ways (process=False): trimesh would merge them
    soup = Mesh(blob.vertices[blob.faces.ravel()], np.arange(3 * blob.n_faces).reshape(-1, 3))
    t = soup.to_trimesh()
    assert len(t.vertices) == 3 * blob.n_faces
    assert Mesh.from_trimesh(t).n_vertices == 3 * blob.n_faces


def test_vertex_colours_come_and_go_with_the_trimesh(blob):
    """A trimesh's vertex colours were dropped by from_trimesh (and to_trimesh wrote none):
    render(scene with [color_material], trimesh) said the mesh had no vertex colours. Now
    kept both ways (8 bits, as trimesh holds them), per split vertex of crease normals too;
    a trimesh without colours gives none (not trimesh's made-up default)."""
    rgb = np.random.default_rng(3).integers(0, 256, size=(blob.n_vertices, 3)) / 255.0
    t = _tm(blob)
    t.visual.vertex_colors = np.rint(255 * rgb).astype(np.uint8)
    m = Mesh.from_trimesh(t)
    np.testing.assert_array_equal(m.colors[:, :3], rgb)
    assert Mesh.from_trimesh(_tm(blob)).colors is None
    creased = compute_normals(blob.with_colors(rgb), "area", 30.0)
    out = creased.to_trimesh()
    V, F, _ = creased.per_vertex()
    assert len(out.vertices) == len(V) > blob.n_vertices
    np.testing.assert_array_equal(out.visual.vertex_colors[F][..., :3] / 255.0, rgb[blob.faces])
    sc = fit_camera(default_scene(), blob).with_overrides(
        {"image": {"width": 32, "height": 32}, "color_material": {}}
    )
    drawn = meshlight.render(sc, t)
    np.testing.assert_array_equal(drawn.rgb, meshlight.render(sc, blob.with_colors(rgb)).rgb)


def test_the_guide_names_every_array_that_travels_across(blob):
    """docs/pages/index.md's "What travels across" named vertices, faces and normals after
    vertex colours had started to travel both ways too (3fa7764)."""
    rgb = np.random.default_rng(1).integers(0, 256, (blob.n_vertices, 3)) / 255.0
    mesh = compute_normals(blob.with_colors(rgb), "area")
    back = Mesh.from_trimesh(mesh.to_trimesh())
    travels = [
        f.name
        for f in dataclasses.fields(Mesh)
        if isinstance(getattr(mesh, f.name), np.ndarray)
        and np.array_equal(getattr(back, f.name), getattr(mesh, f.name))
    ]
    assert travels == ["vertices", "faces", "normals", "colors"]
    page = (Path(__file__).resolve().parents[1] / "docs" / "pages" / "index.md").read_text()
    section = page.split("What travels across", 1)[1].split("\n## ", 1)[0]
    for name in travels:
        assert name in section, name


def test_one_8_bit_conversion_for_files_and_trimesh(blob, tmp_path):
    """The 8-bit colours of to_trimesh and of PLY files came from two copies of one line:
    now both from mesh.colors_8bit, on the vertices of per_vertex."""
    assert (colors_8bit(np.arange(256) / 255.0) == np.arange(256)).all()
    rgb = np.random.default_rng(2).uniform(0.0, 1.0, (blob.n_vertices, 3))
    creased = compute_normals(blob.with_colors(rgb), "area", 30.0)
    V, _, _ = creased.per_vertex()
    want = colors_8bit(creased.per_vertex_colors())
    assert len(V) > blob.n_vertices and want.shape == (len(V), 4)
    np.testing.assert_array_equal(creased.to_trimesh().visual.vertex_colors, want)
    meshlight.save_mesh(creased, tmp_path / "c.ply")
    read = trimesh.load(tmp_path / "c.ply", process=False)
    np.testing.assert_array_equal(read.vertices, V)
    np.testing.assert_array_equal(read.visual.vertex_colors, want)


def test_normals_trimesh_would_compute_are_not_taken(blob):
    t = _tm(blob)
    assert Mesh.from_trimesh(t).normals is None  # none given: the caller's weighting applies
    t.vertex_normals  # noqa: B018 (trimesh computes and caches them: now the mesh has them)
    assert Mesh.from_trimesh(t).normals is not None
    given = trimesh.Trimesh(blob.vertices, blob.faces, vertex_normals=-blob.vertices, process=False)
    N = Mesh.from_trimesh(given).normals
    expect = -blob.vertices / np.linalg.norm(blob.vertices, axis=1, keepdims=True)
    assert np.allclose(N, expect, atol=1e-12)  # trimesh keeps given normals (unit)


def test_crease_normals_split_vertices_as_files_do():
    cube = trimesh.creation.box()
    creased = compute_normals(cube, "area", crease_angle_deg=30.0)
    assert creased.n_vertices == 8 and creased.normal_faces is not None
    t = creased.to_trimesh()
    assert len(t.vertices) == 24  # one vertex per (corner, face normal) pair
    N = np.asarray(t.vertex_normals)
    face_n = np.asarray(t.face_normals)
    assert np.allclose(N[t.faces[:, 0]], face_n, atol=1e-12)


def test_normals_agree_with_trimesh(blob):
    """trimesh's vertex_normals weight each face by its corner angle: meshlight's "angle"
    matches them to 1e-5 degrees; its "uniform" is trimesh's mean_vertex_normals and its
    "area" the sum of the faces' cross products (area x unit normal), both to 1e-9."""
    t = _tm(blob)
    V, F = blob.vertices, blob.faces

    def degrees(a, b):
        return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))).max()

    assert degrees(vertex_normals(V, F, "angle"), t.vertex_normals) < 1e-5
    mean = trimesh.geometry.mean_vertex_normals(len(V), F, t.face_normals)
    assert np.allclose(vertex_normals(V, F, "uniform"), mean, atol=1e-9)
    cross = trimesh.triangles.cross(t.triangles)
    area = np.asarray(t.faces_sparse @ cross)
    area /= np.linalg.norm(area, axis=1, keepdims=True)
    assert np.allclose(vertex_normals(V, F, "area"), area, atol=1e-9)
    # the weightings really differ on this mesh (so the agreements above say something)
    assert degrees(vertex_normals(V, F, "area"), t.vertex_normals) > 1.0


def test_every_mesh_function_takes_a_trimesh(blob, tmp_path):
    t = _tm(blob)
    q = meshlight.quality(t)
    assert q.pop("name") == "trimesh"
    expect = meshlight.quality(blob)
    expect.pop("name")
    assert q == expect
    for weighting in ("uniform", "area", "angle", "max"):
        a, b = compute_normals(t, weighting), compute_normals(blob, weighting)
        assert np.array_equal(a.normals, b.normals)
    a, b = meshlight.simplify(t, ratio=0.5), meshlight.simplify(blob, ratio=0.5)
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
    assert np.array_equal(a.mesh.faces, b.mesh.faces)
    for sub in (meshlight.subdivide_midpoint, meshlight.subdivide_loop):
        a, b = sub(t), sub(blob)
        assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    scene = fit_camera(default_scene().with_overrides({"image.width": 64, "image.height": 64}), t)
    cam = CameraMatrices.from_camera(scene.camera, 64, 64)
    a = meshlight.refine_silhouette(t, cam, max_error_px=0.5)
    b = meshlight.refine_silhouette(blob, cam, max_error_px=0.5)
    assert np.array_equal(a.vertices, b.vertices)
    fine = meshlight.subdivide_midpoint(blob)
    a = meshlight.refine_silhouette(t, cam, max_error_px=0.5, surface=_tm(fine))
    b = meshlight.refine_silhouette(blob, cam, max_error_px=0.5, surface=fine)
    assert np.array_equal(a.vertices, b.vertices)
    a, b = meshlight.render(scene, t), meshlight.render(scene, blob)
    assert np.array_equal(a.rgb, b.rgb) and a.mask.sum() > 500
    path = meshlight.save_mesh(t, tmp_path / "t.ply")
    assert np.array_equal(meshlight.load_mesh(path).vertices, blob.vertices)
    from meshlight.geometry.silhouette import silhouette_edges

    eye = scene.camera.eye
    assert np.array_equal(silhouette_edges(t, eye), silhouette_edges(blob, eye))


def test_hausdorff_and_loop_limit_take_trimesh(blob):
    pytest.importorskip("igl")
    from meshlight.geometry.hausdorff import hausdorff, normal_deviation_deg
    from meshlight.geometry.loop_limit import limit_mesh

    coarse = meshlight.simplify(blob, ratio=0.5).mesh
    a = hausdorff(coarse.to_trimesh(), _tm(blob))
    b = hausdorff(coarse, blob)
    assert a.max == b.max and a.mean == b.mean
    assert normal_deviation_deg(coarse.to_trimesh(), _tm(blob)) == normal_deviation_deg(
        coarse, blob
    )
    a, b = limit_mesh(_tm(blob), 1), limit_mesh(blob, 1)
    assert np.array_equal(a.vertices, b.vertices)


def test_raycast_takes_trimesh(blob):
    from meshlight.renderer.raycast import engine_available

    if not engine_available()[0]:
        pytest.skip(engine_available()[1])
    o, d = np.array([0.3, -0.2, 5.0]), np.array([0.0, 0.0, -1.0])
    a, b = meshlight.raycast(_tm(blob), o, d), meshlight.raycast(blob, o, d)
    assert a.face == b.face and a.distance == b.distance
    a = meshlight.raycast([_tm(blob), blob], o, d)
    assert a.object in (0, 1)


def test_a_trimesh_scene_is_joined_with_its_transforms(blob):
    s = trimesh.Scene()
    s.add_geometry(_tm(blob), transform=trimesh.transformations.translation_matrix([5, 0, 0]))
    m = as_mesh(s)
    assert np.allclose(m.vertices, blob.vertices + [5, 0, 0], atol=1e-12)


def test_other_objects_are_refused_in_one_line():
    with pytest.raises(MeshlightError, match=r"^mesh must be a meshlight Mesh or a trimesh"):
        meshlight.quality(np.zeros((3, 3)))
    with pytest.raises(MeshlightError, match="trimesh.Trimesh"):
        Mesh.from_trimesh(trimesh.PointCloud(np.zeros((3, 3))))


def test_render_a_mesh_alone_frames_it(blob):
    """render(mesh): the default scene, the camera at 4 bounding radii along +z from the
    bounding box's centre (the default sphere's framing), normals by the scene's weighting."""
    image = meshlight.render(_tm(blob))
    assert (image.width, image.height) == (512, 512)
    scene = fit_camera(default_scene(), blob)
    V = blob.vertices
    centre = (V.min(axis=0) + V.max(axis=0)) / 2
    radius = np.linalg.norm(V - centre, axis=1).max()
    assert np.array_equal(scene.camera.target, centre)
    assert np.allclose(scene.camera.eye, centre + [0, 0, 4 * radius], rtol=0, atol=1e-15)
    expect = meshlight.render(scene, compute_normals(blob, "uniform"))
    assert np.array_equal(image.rgb, expect.rgb) and np.array_equal(image.mask, expect.mask)
    rows, cols = np.nonzero(image.mask)  # the blob's box centre projects to the image centre
    assert abs((rows.min() + rows.max() + 1) / 2 - 256) < 30
    # a sphere seen this way is the default scene's picture
    ball = meshlight.sphere("icosahedron", level=3)
    ref = meshlight.render(default_scene())
    assert np.array_equal(meshlight.render(ball).rgb, ref.rgb)
    with pytest.raises(MeshlightError, match="give a Scene"):
        meshlight.render(ball, ball)


def test_mesh_module_does_not_import_trimesh():
    code = (
        "import sys, numpy as np; from meshlight.mesh import Mesh, as_mesh;"
        "m = as_mesh(Mesh(np.eye(3), [[0, 1, 2]]));"
        "print('trimesh' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_world_objects_take_trimesh(blob):
    from meshlight.renderer.world import World, WorldObject

    world = World.of(_tm(compute_normals(blob, "area")))
    assert isinstance(world.objects[0].mesh, Mesh)
    assert np.array_equal(world.objects[0].mesh.vertices, blob.vertices)
    assert WorldObject(_tm(blob)).name == "trimesh"
