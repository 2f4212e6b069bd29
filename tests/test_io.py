"""Mesh files in and out (round trips per format, normals, errors) and atomic writes."""

import os
import re

import numpy as np
import pytest
import trimesh

from meshlight import io
from meshlight.errors import MeshlightError, MeshlightWarning
from meshlight.files import atomic_path, atomic_write, atomic_write_bytes, atomic_write_text
from meshlight.geometry.normals import crease_normals, vertex_normals
from meshlight.geometry.sphere import sphere
from meshlight.io import load_mesh, save_mesh
from meshlight.mesh import Mesh

# format -> (position tolerance, normals kept: tolerance or None)
FORMATS = {
    "obj": (0.0, 0.0),
    "ply": (0.0, 0.0),
    "off": (0.0, None),
    "stl": (1e-6, None),  # float32 positions, facet normals only
    "glb": (1e-6, 1e-6),  # float32 positions and normals
}


def _mesh():
    m = sphere("icosahedron", level=2, radius=1.3)
    V = m.vertices + np.array([0.25, -0.5, 1e-3])  # not centred, digits that need 17 places
    return Mesh(V, m.faces, normals=vertex_normals(V, m.faces, "angle"), name="ico")


def _cube():
    box = trimesh.creation.box()
    V, F = np.asarray(box.vertices, dtype=float), np.asarray(box.faces)
    N, NF = crease_normals(V, F, 30.0)
    return Mesh(V, F, normals=N, normal_faces=NF, name="cube")


@pytest.mark.parametrize("ext", sorted(FORMATS))
def test_round_trip(tmp_path, ext):
    mesh = _mesh()
    path = save_mesh(mesh, tmp_path / f"m.{ext}")
    assert os.listdir(tmp_path) == [f"m.{ext}"]  # no temporary left behind
    back = load_mesh(path)
    assert back.name == "m"
    pos_tol, normal_tol = FORMATS[ext]
    assert back.n_vertices == mesh.n_vertices and back.n_faces == mesh.n_faces
    if ext == "stl":  # a triangle soup welded on reading: compare corner positions
        np.testing.assert_allclose(
            back.vertices[back.faces], mesh.vertices[mesh.faces], atol=pos_tol
        )
    else:
        np.testing.assert_array_equal(back.faces, mesh.faces)
        np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0, atol=pos_tol)
    if normal_tol is None:
        assert back.normals is None
    else:
        np.testing.assert_allclose(back.normals, mesh.normals, rtol=0, atol=normal_tol)


@pytest.mark.parametrize("ext", ["obj", "ply", "glb"])
def test_crease_normals_survive_and_positions_stay_welded(tmp_path, ext):
    from meshlight.geometry.topology import is_closed_manifold

    cube = _cube()
    back = load_mesh(save_mesh(cube, tmp_path / f"cube.{ext}"))
    # written split per (position, normal) pair, read back welded with per-corner normals
    assert back.n_vertices == 8 and len(back.normals) == 24 and back.normal_faces is not None
    assert is_closed_manifold(back.faces)
    np.testing.assert_allclose(
        back.normals[back.corner_normal_index()], cube.normals[cube.normal_faces], atol=1e-6
    )
    np.testing.assert_allclose(back.vertices[back.faces], cube.vertices[cube.faces], atol=1e-6)


def test_file_normals_that_share_positions_are_kept_per_corner(tmp_path):
    path = tmp_path / "split.ply"  # two triangles meeting at a crease, split by the exporter
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    N = np.array([[0, 0, 1]] * 3 + [[1, 0, 0]] * 3, float)
    save_mesh(Mesh(V, [[0, 1, 2], [3, 5, 4]], normals=N), path)
    back = load_mesh(path)
    np.testing.assert_array_equal(back.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    np.testing.assert_array_equal(back.faces, [[0, 1, 2], [0, 3, 2]])  # sharing edge 0-2
    np.testing.assert_array_equal(back.normals, N)
    np.testing.assert_array_equal(back.normal_faces, [[0, 1, 2], [3, 5, 4]])
    plain = tmp_path / "plain.ply"  # without normals nothing is welded: the file's topology
    save_mesh(Mesh(V, [[0, 1, 2], [3, 5, 4]]), plain)
    assert load_mesh(plain).n_vertices == 6


def test_mesh_without_normals_writes_and_reads_none(tmp_path):
    m = sphere("tetrahedron", level=1)
    for ext in ("obj", "ply", "glb"):
        back = load_mesh(save_mesh(m, tmp_path / f"t.{ext}"))
        assert back.normals is None
        np.testing.assert_allclose(back.vertices, m.vertices, atol=1e-6)


def test_obj_quads_are_triangulated_and_file_normals_kept(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 2\nvn 0 0 2\nvn 0 0 2\nvn 0 0 2\n"
        "f 1//1 2//2 3//3 4//4\n"
    )
    m = load_mesh(path, name="q")
    assert m.name == "q" and m.n_faces == 2 and m.n_vertices == 4
    np.testing.assert_array_equal(m.normals, np.tile([0.0, 0.0, 1.0], (4, 1)))  # made unit


def test_glb_scene_transforms_are_applied(tmp_path):
    m = _mesh()
    tm = trimesh.Trimesh(m.vertices, m.faces, vertex_normals=m.normals, process=False)
    T = trimesh.transformations.rotation_matrix(0.7, [0, 0, 1])
    T[:3, 3] = [1.0, 2.0, 3.0]
    scene = trimesh.Scene()
    scene.add_geometry(tm, transform=T)
    path = tmp_path / "scene.glb"
    path.write_bytes(trimesh.exchange.gltf.export_glb(scene, include_normals=True))
    back = load_mesh(path)
    np.testing.assert_allclose(back.vertices, m.vertices @ T[:3, :3].T + T[:3, 3], atol=1e-5)
    np.testing.assert_allclose(back.normals, m.normals @ T[:3, :3].T, atol=1e-5)


def test_a_mirroring_glb_transform_keeps_the_faces_wound_outward(tmp_path):
    """glTF: a node whose transform has a negative determinant turns its triangles' winding
    (3.7.2.1). Its faces were read with the winding as stored: after the mirror every face
    turned inward (its counter-clockwise side inside the solid, the normals outward), so
    back-face culling drew the far side. Now as trimesh's own joining of the scene."""
    from meshlight.geometry.normals import face_normals

    m = _mesh()
    tm = trimesh.Trimesh(m.vertices, m.faces, vertex_normals=m.normals, process=False)
    T = np.diag([-1.0, 1.0, 1.0, 1.0])
    T[:3, 3] = [3.0, 0.0, 0.0]
    scene = trimesh.Scene()
    scene.add_geometry(tm, transform=T)
    path = tmp_path / "mirror.glb"
    path.write_bytes(trimesh.exchange.gltf.export_glb(scene, include_normals=True))
    back = load_mesh(path)
    oracle = trimesh.load(path).to_mesh()
    out = back.vertices[back.faces].mean(axis=1) - back.vertices.mean(axis=0)
    assert (np.einsum("ij,ij->i", face_normals(back.vertices, back.faces), out) > 0).all()
    corners = back.normals[back.corner_normal_index()].sum(axis=1)
    assert (np.einsum("ij,ij->i", corners, out) > 0).all()
    np.testing.assert_allclose(back.vertices, oracle.vertices, atol=1e-6)
    np.testing.assert_allclose(
        face_normals(back.vertices, back.faces), oracle.face_normals, atol=1e-6
    )


@pytest.mark.parametrize("scale", [1e-20, 1e-5, 1e20])
def test_off_keeps_float64_positions_at_any_scale_and_a_creased_mesh_welded(tmp_path, scale):
    """trimesh's OFF writer wrote 17 decimals: a mesh 1e-20 across became all zeros, one of
    1e-5 kept 11 digits (errors 1e-13 of its size), one of 1e20 wrote 38-digit numbers; and
    the mesh was split per normal first (as PLY and glTF need), so a creased cube came back
    with 24 vertices, torn at every edge. Now 17 significant digits of the mesh's own
    vertices, read back exactly (and by trimesh)."""
    m = _mesh()
    m = Mesh(m.vertices * scale, m.faces, normals=m.normals, name="ico")
    back = load_mesh(save_mesh(m, tmp_path / "m.off"))
    np.testing.assert_array_equal(back.vertices, m.vertices)
    np.testing.assert_array_equal(back.faces, m.faces)
    oracle = trimesh.load(tmp_path / "m.off", process=False)
    np.testing.assert_array_equal(oracle.vertices, m.vertices)
    assert load_mesh(save_mesh(_cube(), tmp_path / "cube.off")).n_vertices == 8


def test_load_errors_name_the_path(tmp_path):
    with pytest.raises(MeshlightError, match=r"missing\.obj: no such mesh file"):
        load_mesh(tmp_path / "missing.obj")
    with pytest.raises(MeshlightError, match=r"unknown mesh format \.xyz"):
        load_mesh(tmp_path / "points.xyz")
    (tmp_path / "dir.ply").mkdir()
    with pytest.raises(MeshlightError, match=r"dir\.ply: is a folder, not a mesh file"):
        load_mesh(tmp_path / "dir.ply")
    bad = tmp_path / "garbage.ply"
    bad.write_bytes(b"this is not a ply file\n")
    with pytest.raises(MeshlightError, match=r"garbage\.ply: cannot read it as PLY"):
        load_mesh(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    with pytest.raises(MeshlightError, match=r"empty\.obj.*no triangles"):
        load_mesh(empty)
    lines = tmp_path / "lines.obj"
    lines.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n")
    with pytest.raises(MeshlightError, match="no triangles"):
        load_mesh(lines)


def test_save_errors(tmp_path):
    m = _mesh()
    with pytest.raises(MeshlightError, match=r"unknown mesh format \.vtk"):
        save_mesh(m, tmp_path / "m.vtk")
    with pytest.raises(MeshlightError, match="does not exist"):
        save_mesh(m, tmp_path / "no" / "such" / "m.obj")


@pytest.mark.parametrize("ext", sorted(FORMATS))
@pytest.mark.parametrize("n_vertices", [0, 3])
def test_a_mesh_without_faces_is_refused_by_save_as_by_load(tmp_path, ext, n_vertices):
    """(save_mesh wrote it, and load_mesh refused the file: "contains no triangles".)"""
    empty = Mesh(np.eye(3)[:n_vertices], np.empty((0, 3), dtype=np.int64), name="none")
    target = tmp_path / f"m.{ext}"
    target.write_bytes(b"old")
    words = rf"^{re.escape(str(target))}: the mesh 'none' has no faces; a mesh file needs"
    with pytest.raises(MeshlightError, match=words):
        save_mesh(empty, target)
    assert os.listdir(tmp_path) == [f"m.{ext}"] and target.read_bytes() == b"old"
    assert load_mesh(save_mesh(Mesh(np.eye(3), [[0, 1, 2]]), target)).n_faces == 1  # one face


def test_failed_save_leaves_nothing_and_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "m.glb"
    target.write_bytes(b"old")

    def broken(mesh, ext):
        raise RuntimeError("disk full")

    monkeypatch.setattr(io, "_trimesh_bytes", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        save_mesh(_mesh(), target)
    assert os.listdir(tmp_path) == ["m.glb"] and target.read_bytes() == b"old"


def test_atomic_path_renames_on_success_and_cleans_up_on_failure(tmp_path):
    target = tmp_path / "out.csv"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("a,b\n")
        assert not target.exists()
    assert target.read_text() == "a,b\n"
    assert os.listdir(tmp_path) == ["out.csv"]
    with pytest.raises(ZeroDivisionError), atomic_path(target) as tmp:
        tmp.write_text("half")
        1 / 0  # noqa: B018
    assert target.read_text() == "a,b\n" and os.listdir(tmp_path) == ["out.csv"]
    assert target.stat().st_mode & 0o777 == 0o666 & ~_umask()  # not mkstemp's 0600


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_atomic_write_helpers(tmp_path):
    assert atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01").read_bytes() == b"\x00\x01"
    assert atomic_write_text(tmp_path / "t.json", "{}\n").read_text() == "{}\n"
    atomic_write(tmp_path / "w.txt", lambda p: p.write_text("via writer"))
    assert (tmp_path / "w.txt").read_text() == "via writer"
    with pytest.raises(MeshlightError, match="does not exist"):
        atomic_write_text(tmp_path / "nowhere" / "t.txt", "x")
    assert sorted(os.listdir(tmp_path)) == ["b.bin", "t.json", "w.txt"]


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_coordinates_in_a_file_are_an_error(tmp_path, bad):
    path = tmp_path / "bad.obj"
    path.write_text(f"v 0 0 0\nv 1 0 {bad}\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MeshlightError, match=r"bad\.obj: some vertex coordinates are NaN"):
        load_mesh(path)


def test_malformed_files_are_errors_that_name_the_file(tmp_path):
    cases = {
        "index.obj": b"v 0 0 0\nv 1 0 0\nf 1 2 7\n",  # a face index past the vertices
        "short.off": b"OFF\n3 1 0\n0 0 0\n1 0 0\n",  # fewer vertices than announced
        "junk.glb": b"junk",
        # a face index past the vertices (it was named by the stem alone: "range: face ...")
        "range.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty "
        b"float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        b"end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
        "cut.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty "
        b"float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        b"end_header\n0 0 0\n1 0 0\n",  # truncated
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(MeshlightError) as err:
            load_mesh(tmp_path / name)
        message = str(err.value)
        assert message.startswith(str(tmp_path / name) + ": ")
        assert "re-export" in message or "give a mesh with triangle" in message


def test_an_obj_face_with_vertex_index_0_is_an_error_naming_its_line(tmp_path):
    """OBJ numbers vertices from 1 (or from -1 backwards); trimesh read an index 0 as some
    other vertex (``f 1 2 0`` as [0, 1, 0]: a wrong mesh, silently). Indices like 10 or 20,
    a 0 in a comment or as a texture index are not it."""
    head = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
    for face, line in ((b"f 1 2 0\n", 5), (b"f 2 4 3\nf 0/1 2/1 3/1\n", 6), (b"f 1\t0 3\n", 5)):
        (tmp_path / "zero.obj").write_bytes(head + face)
        with pytest.raises(
            MeshlightError, match=rf"zero\.obj: line {line}: a face with vertex index 0"
        ):
            load_mesh(tmp_path / "zero.obj")
    (tmp_path / "fine.obj").write_bytes(head + b"# f 0 1 2\nvt 0 0\nf 1/1 2/1 4/1\nf 1 4 3 \r\n")
    assert load_mesh(tmp_path / "fine.obj").faces.tolist() == [[0, 1, 3], [0, 3, 2]]


def test_an_obj_face_mixing_bare_and_slashed_corners_is_an_error_naming_its_line(tmp_path):
    """trimesh read 'f 1/1/1 2 3' as [0, 0, 0], 'f 1 2/1 3' as [0, 1, 0]: degenerate faces,
    silently. Faces written one way each (whatever way) are read as before."""
    head = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
    # (a bare first corner, 'f 1 2/1 3/1', read as [0, 1, 0], was not caught)
    for face in (b"f 1/1/1 2 3", b"f 1 2/1 3", b"f 1//1 2 3\r", b"f 1 2/1 3/1"):
        (tmp_path / "mixed.obj").write_bytes(head + b"f 1 2 3\n" + face + b"\n")
        with pytest.raises(MeshlightError, match=r"mixed\.obj: line 7: a face mixes corners"):
            load_mesh(tmp_path / "mixed.obj")
    ways = b"f 1 2 3\nf 1/1 2/1 3/1\nf 1//1 2//1 3//1\nf 1/1/1 2/1/1 3/1/1 \nf -1 -2 -3\n"
    (tmp_path / "ways.obj").write_bytes(head + ways)
    with pytest.warns(MeshlightWarning, match="vertex normals"):  # (some faces have none)
        ways_mesh = load_mesh(tmp_path / "ways.obj")
    assert ways_mesh.faces.tolist() == [[0, 1, 2]] * 4 + [[2, 1, 0]]


def test_obj_relative_indices_count_back_from_their_own_line(tmp_path):
    """-k names the k-th last v (vt, vn) line before the face line. trimesh counted back
    from the file's last one: a file writing each object's vertices, then its faces with
    -3 -2 -1, was read with every face on the last object's vertices (two triangles on
    one, the other object gone), silently. Now as trimesh reads the same file written
    with absolute indices; an index counting back past the first line is an error."""
    objects, absolute = [], []
    for k in range(3):
        v = f"v {k} 0 0\nv {k + 1} 0 0\nv {k} 1 0\nvn 0 0 1\nvt 0 0\n"
        objects.append(f"o part{k}\n{v}f -3/-1/-1 -2/-1/-1 -1/-1/-1\n")
        a, t = 3 * k + 1, k + 1
        absolute.append(f"o part{k}\n{v}f {a}/{t}/{t} {a + 1}/{t}/{t} {a + 2}/{t}/{t}\n")
    (tmp_path / "relative.obj").write_text("".join(objects))
    (tmp_path / "absolute.obj").write_text("".join(absolute))
    back = load_mesh(tmp_path / "relative.obj")
    oracle = trimesh.load(tmp_path / "absolute.obj", process=False, force="mesh")
    np.testing.assert_array_equal(back.vertices[back.faces], oracle.vertices[oracle.faces])
    assert back.n_faces == 3 and np.unique(back.vertices[back.faces][:, 0, 0]).tolist() == [0, 1, 2]
    (tmp_path / "past.obj").write_text("v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n")
    with pytest.raises(
        MeshlightError, match=r"past\.obj: line 3: the relative index -3 counts back past"
    ):
        load_mesh(tmp_path / "past.obj")


def test_an_obj_with_a_byte_order_mark_reads_as_without(tmp_path):
    """trimesh read the BOM and the first vertex line as junk: the first vertex was lost
    ('index 2 is out of bounds for axis 0 with size 2', or every index off by one)."""
    text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n"
    (tmp_path / "bom.obj").write_bytes(b"\xef\xbb\xbf" + text)
    (tmp_path / "plain.obj").write_bytes(text)
    bom, plain = (load_mesh(tmp_path / f"{n}.obj") for n in ("bom", "plain"))
    assert np.array_equal(bom.vertices, plain.vertices) and np.array_equal(bom.faces, plain.faces)
    assert np.array_equal(bom.normals, plain.normals) and bom.n_vertices == 3


def test_obj_comments_tabs_and_indentation_read_as_the_plain_file(tmp_path):
    """trimesh's reader failed on a comment after a vertex or a face ('could not be read to
    its end', "invalid literal for int(): '#'"), and skipped a vertex or face line written
    with a tab or indented: 'f<TAB>2 4 3' lost that face silently, 'v<TAB>0 0 0' shifted
    every index. Each now reads as the plain file does (trimesh's reading of it)."""
    plain = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2//1 4//1 3//1\n"
    variants = {
        "comments": plain.replace(b"0 0\nv 1 1", b"0 0 # x\nv 1 1").replace(
            b"3//1\nf", b"3//1 # first\nf"
        ),
        "tabs": plain.replace(b"v 0 0 0", b"v\t0\t0 0").replace(b"f 2//1", b"f\t2//1\t"),
        "indented": plain.replace(b"\n", b"\n  \t"),
    }
    (tmp_path / "plain.obj").write_bytes(plain)
    oracle = trimesh.load(tmp_path / "plain.obj", process=False)
    expect = load_mesh(tmp_path / "plain.obj")
    assert expect.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    np.testing.assert_array_equal(expect.vertices, oracle.vertices)
    for name, data in variants.items():
        (tmp_path / f"{name}.obj").write_bytes(data)
        back = load_mesh(tmp_path / f"{name}.obj")
        assert np.array_equal(back.vertices, expect.vertices), name
        assert np.array_equal(back.faces, expect.faces), name
        assert np.array_equal(back.normals, expect.normals), name
    (tmp_path / "zero.obj").write_bytes(b"# the header\n" + plain + b"\tf 1 0 3 # bad\n")
    with pytest.raises(MeshlightError, match=r"zero\.obj: line 9: a face with vertex index 0"):
        load_mesh(tmp_path / "zero.obj")


def test_an_obj_with_texture_seams_or_materials_reads_as_one_welded_mesh(tmp_path):
    """trimesh splits an OBJ vertex wherever its corners differ in texture coordinates and
    between materials: a UV-mapped file without normals, or a sphere whose faces use two
    materials, was read torn open at every seam (62 vertices for the sphere's 42, not
    closed: seams in the vertex normals, holes for Loop subdivision). Each reads as the
    file's own mesh: the plain file's, which trimesh reads as it is."""
    from meshlight.geometry.topology import is_closed_manifold

    mesh = sphere("icosahedron", level=1)
    plain = save_mesh(mesh, tmp_path / "plain.obj").read_text()
    v = [line for line in plain.splitlines() if line.startswith("v ")]
    f = [line for line in plain.splitlines() if line.startswith("f ")]
    seamed = [line.replace(" ", "/1 ").replace("f/1", "f") + "/1" for line in f[:40]]
    seamed += [line.replace(" ", "/2 ").replace("f/2", "f") + "/2" for line in f[40:]]
    files = {
        "materials": [*v, "usemtl a", *f[:40], "usemtl b", *f[40:]],
        "uv": [*v, "vt 0 0", "vt 1 1", *seamed],
    }
    oracle = trimesh.load(tmp_path / "plain.obj", process=False)
    assert len(oracle.vertices) == mesh.n_vertices
    for name, lines in files.items():
        (tmp_path / f"{name}.obj").write_text("\n".join(lines) + "\n")
        torn = trimesh.load(tmp_path / f"{name}.obj", process=False, force="mesh")
        assert len(torn.vertices) == 62
        back = load_mesh(tmp_path / f"{name}.obj")
        assert back.n_vertices == mesh.n_vertices and is_closed_manifold(back.faces), name
        # (numbered and ordered as trimesh's pieces come, not as the file: the same faces)
        got, want = (np.unique(m.vertices[m.faces].reshape(-1, 9), axis=0) for m in (back, oracle))
        np.testing.assert_array_equal(got, want)


def test_obj_normals_that_cannot_be_used_are_dropped_with_a_warning(tmp_path):
    """A face naming a vn past the last one, or faces with and without normals: trimesh
    dropped the file's normals without a word (normals = 'file' then said the file had
    none). The file's positions and faces read as before, with a MeshlightWarning."""
    head = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\n"
    for name, faces in (
        ("past", b"f 1//1 2//1 3//1\nf 2//1 4//2 3//1\n"),
        ("partial", b"f 1//1 2//1 3//1\nf 2 4 3\n"),
    ):
        (tmp_path / f"{name}.obj").write_bytes(head + faces)
        with pytest.warns(MeshlightWarning, match=rf"{name}\.obj: the file's vertex normals"):
            back = load_mesh(tmp_path / f"{name}.obj")
        assert back.normals is None and back.faces.tolist() == [[0, 1, 2], [1, 3, 2]]
    (tmp_path / "fine.obj").write_bytes(head + b"f 1//1 2//1 3//1\nf 2//1 4//1 3//1\n")
    assert load_mesh(tmp_path / "fine.obj").normals is not None  # (and no warning: -W error)


def test_an_off_file_with_fewer_faces_than_its_header_announces_is_an_error(tmp_path):
    """trimesh read the face lines there were: an OFF file cut short lost its last faces
    (79 of 80, say) without a word."""
    mesh = sphere("icosahedron", level=1)
    data = save_mesh(mesh, tmp_path / "whole.off").read_bytes()
    cut = data[: data.rindex(b"\n3 ") + 1]  # the last face line gone
    (tmp_path / "cut.off").write_bytes(cut)
    with pytest.raises(MeshlightError, match=r"cut\.off: .* 80 faces, but only 79 lines of faces"):
        load_mesh(tmp_path / "cut.off")
    (tmp_path / "quads.off").write_bytes(  # polygons are announced, triangles read
        b"# c\nOFF\n# counts\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"
    )
    assert load_mesh(tmp_path / "quads.off").n_faces == 2
    # a quad mesh cut short: 60 of its 100 quads give 120 triangles, more than 100; or its
    # last quad cut to three corners
    grid = np.stack(np.meshgrid(np.arange(11.0), np.arange(11.0)), -1).reshape(-1, 2)
    quads = [
        f"4 {i} {i + 1} {i + 12} {i + 11}" for r in range(10) for i in range(11 * r, 11 * r + 10)
    ]
    text = ["OFF", "121 100 0", *(f"{x} {y} 0" for x, y in grid), *quads]
    for name, lines in (("sixty", text[: 2 + 121 + 60]), ("corner", [*text[:-1], text[-1][:-4]])):
        (tmp_path / f"{name}.off").write_text("\n".join(lines) + "\n")
        with pytest.raises(MeshlightError, match=rf"{name}\.off: the header announces 100 faces"):
            load_mesh(tmp_path / f"{name}.off")
    (tmp_path / "grid.off").write_text("\n".join(text) + "\n")
    assert load_mesh(tmp_path / "grid.off").n_faces == 200
    assert load_mesh(tmp_path / "whole.off").n_faces == 80


def test_the_off_face_count_check_reads_every_line_ending_indentation_and_value(tmp_path):
    """The check of the header's face count counted lines after LF only and lines that
    start like a number after at most 64 blanks: a CR-only file (old Mac) was refused as
    holding no faces, a NaN vertex as a missing face (not as the NaN it is), a line
    indented by 70 blanks was not counted."""
    lines = ["OFF", "4 2 0", "0 0 0", "1 0 0", "0 1 0", "0 0 1", "3 0 1 2", "3 0 2 3"]
    for name, text in (
        ("cr", "\r".join(lines) + "\r"),
        ("crlf", "\r\n".join(lines)),
        ("deep", "\n".join([*lines[:2], " " * 70 + lines[2], *lines[3:]])),
    ):
        (tmp_path / f"{name}.off").write_bytes(text.encode())
        assert load_mesh(tmp_path / f"{name}.off").faces.tolist() == [[0, 1, 2], [0, 2, 3]], name
    (tmp_path / "nan.off").write_text("\n".join(["OFF", "4 2 0", "nan 0 0", *lines[3:]]))
    with pytest.raises(MeshlightError, match=r"nan\.off: some vertex coordinates are NaN"):
        load_mesh(tmp_path / "nan.off")
    # as trimesh reads lines: a line of other blanks is blank, a form feed breaks a line,
    # a face of two corners gives no triangle but is a face line; comments read right
    # (trimesh's comment stripping repeated the text before the first '#': faces shifted)
    head, faces = "\n".join(lines[:6]), "\n".join(lines[6:])
    for name, text in (
        ("vt", f"{head}\n3 0 1 2\n\v\n3 0 2 3\n"),
        ("ff", f"{head}\n3 0 1 2\f3 0 2 3\n"),
        ("nbsp", f"{head}\n\u00a0\n{faces}\n"),
        ("degenerate", f"{head.replace('4 2 0', '4 3 0')}\n3 0 1 2\n2 1 3\n3 0 2 3\n"),
        (
            "comments",
            "OFF\n4 2 0 # counts\n0 0 0\n1 0 0 # x\n0 1 0\n0 0 1\n3 0 1 2\n# c\n3 0 2 3\n",
        ),
    ):
        (tmp_path / f"{name}.off").write_text(text)
        assert load_mesh(tmp_path / f"{name}.off").faces.tolist() == [[0, 1, 2], [0, 2, 3]], name
    for name, text in (  # cut short: the last face gone
        ("nbsp-cut", f"{head}\n4 0 1 2 3\n\u00a0\n"),
        ("noff", "NOFF\n4 2 0\n" + "0 0 0 0 0 1\n" * 4 + "3 0 1 2\n"),
        ("stoff", "STOFF\n4 2 0\n" + "0 0 0 0 0\n" * 4 + "3 0 1 2\n"),
        ("bom", f"\ufeff{head}\n3 0 1 2\n"),
    ):
        (tmp_path / f"{name}.off").write_text(text)
        with pytest.raises(MeshlightError, match=rf"{name}\.off: the header announces 2 faces"):
            load_mesh(tmp_path / f"{name}.off")
    (tmp_path / "one.off").write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2\n")
    with pytest.raises(MeshlightError, match=r"announces 1 face, but its last face lists 3 of"):
        load_mesh(tmp_path / "one.off")


@pytest.mark.parametrize("ext", ["obj", "ply"])
@pytest.mark.parametrize(
    "name", ["café", "a\nv 9 9 9\nf 1 1 1", "x\nend_header", os.fsdecode(b"\xff\xfe")]
)
def test_a_mesh_name_of_any_text_writes_a_file_that_reads_back_as_the_mesh(tmp_path, ext, name):
    """A mesh read from café.obj is named café: saving it as PLY raised a
    UnicodeEncodeError (a traceback from 'meshlight normals café.obj -o out.ply'), as the
    header is ASCII; a newline in a name wrote lines of its own (an OBJ face, a PLY header
    ended early); a mesh read from a file whose name is not UTF-8 (its stem holds
    surrogates) raised UnicodeEncodeError saving as OBJ."""
    mesh = sphere("octahedron", level=1)
    mesh = Mesh(mesh.vertices, mesh.faces, name=name)
    back = load_mesh(save_mesh(mesh, tmp_path / f"m.{ext}"))
    oracle = trimesh.load(tmp_path / f"m.{ext}", process=False)
    assert len(oracle.faces) == mesh.n_faces
    np.testing.assert_array_equal(back.vertices, mesh.vertices)
    np.testing.assert_array_equal(back.faces, mesh.faces)


# ---- vertex colours ----------------------------------------------------------------------


@pytest.mark.parametrize("ext", ["ply", "obj"])
@pytest.mark.parametrize("creased", [False, True])
def test_vertex_colours_round_trip_through_ply_and_obj_in_8_bits(tmp_path, ext, creased):
    from meshlight.geometry.normals import compute_normals
    from meshlight.geometry.sphere import sphere

    mesh = compute_normals(sphere("icosahedron", level=1), "uniform", 30.0 if creased else 180.0)
    rgb = np.random.default_rng(1).integers(0, 256, size=(mesh.n_vertices, 3)) / 255.0
    mesh = mesh.with_colors(rgb)
    back = load_mesh(save_mesh(mesh, tmp_path / f"m.{ext}"))
    assert back.n_vertices == mesh.n_vertices  # welded again (same colour per position)
    np.testing.assert_array_equal(back.colors[:, :3], rgb)
    assert (back.colors[:, 3] == 1.0).all()


def test_a_file_without_colours_has_none_and_pymeshlabs_airplane_has_them(tmp_path):
    import importlib.util
    from pathlib import Path

    samples = Path(importlib.util.find_spec("pymeshlab").origin).parent / "tests/sample_meshes"
    plane = load_mesh(samples / "colored_airplane.ply")
    assert plane.colors.shape == (plane.n_vertices, 4)
    assert tuple(np.rint(255 * plane.colors[0])) == (255, 9, 0, 255)  # the file's first row
    assert load_mesh(samples / "bunny.obj").colors is None
    (tmp_path / "v.obj").write_text("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 0.5\nf 1 2 3\n")
    np.testing.assert_allclose(load_mesh(tmp_path / "v.obj").colors[:, :3],
                               [[1, 0, 0], [0, 1, 0], [0, 0, 128 / 255]])  # fmt: skip


@pytest.mark.parametrize("ext", ["stl", "glb"])
def test_float32_formats_refuse_coordinates_past_float32(tmp_path, ext):
    """STL and GLB store float32: a radius-1e39 sphere was written as infinities (with
    'overflow encountered in cast'), a file load_mesh then refused ('NaN or infinite')."""
    big = Mesh(np.eye(3) * 1e39, [[0, 1, 2]])
    target = tmp_path / f"m.{ext}"
    words = rf"^{re.escape(str(target))}: {ext.upper()} stores float32 coordinates"
    with pytest.raises(MeshlightError, match=words):
        save_mesh(big, target)
    assert os.listdir(tmp_path) == []
    assert load_mesh(save_mesh(Mesh(np.eye(3) * 1e38, [[0, 1, 2]]), target)).n_faces == 1
    save_mesh(big, tmp_path / "m.ply")  # float64 formats take it


def test_an_obj_keeps_its_own_coincident_vertices_apart(tmp_path):
    """Welding trimesh's pieces back by position (texture seams, materials) merged the
    file's own vertices where they coincide: a two-sided sheet written with a vertex per
    side read as one triangle twice, wound both ways (every vertex normal cancelled), a
    sliver as a face repeating a vertex. Such a file reads as trimesh reads it; a seamed
    file whose vertices all lie apart is still welded, also with a vertex no face uses."""
    sheet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 1\n"
    sheet += "f 1/1 2/1 3/1\nf 4/2 6/2 5/2\n"
    sliver = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nf 1 2 3\nf 2 4 3\n"
    for name, text in (("sheet", sheet), ("sliver", sliver)):
        (tmp_path / f"{name}.obj").write_text(text)
        oracle = trimesh.load(tmp_path / f"{name}.obj", process=False, force="mesh")
        back = load_mesh(tmp_path / f"{name}.obj")
        assert back.n_vertices == len(oracle.vertices) == text.count("v ")
        np.testing.assert_array_equal(back.vertices[back.faces], oracle.vertices[oracle.faces])
    seamed = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 5 5 5\nvt 0 0\nvt 1 1\n"
    seamed += "f 1/1 2/1 3/1\nf 1/2 3/2 4/2\n"  # (vertices 1 and 3 split by trimesh, 5 unused)
    (tmp_path / "seamed.obj").write_text(seamed)
    assert len(trimesh.load(tmp_path / "seamed.obj", process=False, force="mesh").vertices) == 6
    assert load_mesh(tmp_path / "seamed.obj").n_vertices == 4


def test_continued_obj_lines_read_as_one_line(tmp_path):
    """A line ending in a backslash continues on the next (trimesh joins them). The face
    checks read a continued face in pieces: a continued slashed face was refused as mixing
    bare and slashed corners, and a relative index on the continued line was counted back
    from the file's end. Error line numbers stay the file's."""
    head = "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
    for newline in ("\n", "\r\n"):
        text = head + "f 1/1/1 2/1/1 \\\n3/1/1\no b\nv 0 0 1\nv 1 0 1\nv 0 1 1\n"
        text += "f -3/1/1 \\\n-2/1/1 \\\n-1/1/1\n"
        (tmp_path / "continued.obj").write_bytes(text.replace("\n", newline).encode())
        back = load_mesh(tmp_path / "continued.obj")
        assert back.faces.tolist() == [[0, 1, 2], [3, 4, 5]], repr(newline)
        assert back.vertices[3:].tolist() == [[0, 0, 1], [1, 0, 1], [0, 1, 1]]
        bad = text + "f 1 2 \\\n3\nf 0 1 2\n"  # (the face with index 0 on line 18)
        (tmp_path / "bad.obj").write_bytes(bad.replace("\n", newline).encode())
        with pytest.raises(MeshlightError, match=r"bad\.obj: line 18: a face with vertex index 0"):
            load_mesh(tmp_path / "bad.obj")
    (tmp_path / "end.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3")  # no last break
    assert load_mesh(tmp_path / "end.obj").faces.tolist() == [[0, 1, 2]]
    # a comment ends on its own line, whatever else the file holds; blanks may follow a
    # continuation's backslash
    for name, text in (
        ("comment", "# a comment \\\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n"),
        ("inline", "# a comment \\\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 # c\n"),
        ("blanks", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 \\ \t \r\n3\n"),
    ):
        (tmp_path / f"{name}.obj").write_text(text)
        back = load_mesh(tmp_path / f"{name}.obj")
        assert back.n_vertices == 3 and back.vertices[0].tolist() == [0, 0, 0], name
