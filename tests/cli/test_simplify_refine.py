import numpy as np
import pytest

from meshlight.geometry import topology as topo
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight_cli.main import main

io = pytest.importorskip("meshlight.io", reason="meshlight.io (engineer G2) not written yet")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    rows = dict(line.split(": ", 1) for line in out.splitlines()) if code == 0 else {}
    return code, rows, err


@pytest.fixture()
def ball_file(tmp_path):
    path = tmp_path / "ball.ply"
    io.save_mesh(sphere("icosahedron", level=3), path)
    return path


@pytest.mark.parametrize("method", ["fast", "meshlab", "igl"])
def test_simplify_prints_the_report_and_writes_the_mesh(tmp_path, capsys, ball_file, method):
    out = tmp_path / "small.obj"
    code, rows, err = run(
        capsys, "simplify", ball_file, "--faces", 300, "--method", method, "-o", out
    )
    assert code == 0, err
    assert rows["method"] == method
    assert rows["input_faces"] == "1280"
    assert rows["requested_faces"] == "300"
    achieved = int(rows["achieved_faces"])
    assert abs(achieved - 300) <= 3
    assert (rows["euler_before"], rows["euler_after"]) == ("2", "2")
    assert (rows["boundary_loops_before"], rows["boundary_loops_after"]) == ("0", "0")
    assert 0.0 < float(rows["hausdorff_max_pct"]) < 5.0
    assert float(rows["hausdorff_mean"]) <= float(rows["hausdorff_max"])
    assert rows["output"] == str(out.resolve())
    loaded = io.load_mesh(out)
    assert loaded.n_faces == achieved
    assert topo.is_closed_manifold(loaded.faces)


def test_simplify_ratio_and_user_errors(tmp_path, capsys, ball_file):
    code, rows, err = run(capsys, "simplify", ball_file, "--ratio", 0.25, "-o", tmp_path / "q.ply")
    assert code == 0, err
    assert rows["requested_faces"] == "320"
    # a non-manifold fin: igl refuses with a message naming the input and the way out
    m = sphere("icosahedron", level=2)
    V = np.concatenate([m.vertices, [[0.0, 0.0, 3.0]]])
    F = np.concatenate([m.faces, [[m.faces[0, 0], m.faces[0, 1], len(V) - 1]]])
    fin = tmp_path / "fin.ply"
    io.save_mesh(Mesh(V, F), fin)
    code, _, err = run(
        capsys, "simplify", fin, "--faces", 100, "--method", "igl", "-o", tmp_path / "x.ply"
    )
    assert code == 2
    assert err.startswith("error: ") and "edge-manifold" in err and "method='fast'" in err
    code, _, err = run(capsys, "simplify", ball_file, "--faces", 5000, "-o", tmp_path / "x.ply")
    assert code == 2 and "more than the mesh's 1280 faces" in err
    with pytest.raises(SystemExit):  # --faces and --ratio are exclusive (argparse: exit 2)
        main(["simplify", str(ball_file), "--faces", "10", "--ratio", "0.5", "-o", "x.ply"])


def test_refine_a_sphere_scene_through_its_camera(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(
        "[mesh]\n"
        'sphere = { base = "icosahedron", level = 1 }\n'
        "refine_silhouette = { max_error_px = 1.0 }\n"
        "[image]\nwidth = 256\nheight = 256\n"
    )
    out = tmp_path / "refined.ply"
    code, rows, err = run(capsys, "refine", scene, "-o", out)
    assert code == 0, err
    assert rows["faces_before"] == "80"
    assert int(rows["faces_after"]) > 80
    assert (rows["max_error_px"], rows["surface"], rows["image"]) == ("1.0", "sphere", "256x256")
    refined = io.load_mesh(out)
    assert refined.n_faces == int(rows["faces_after"])
    assert topo.is_closed_manifold(refined.faces)
    np.testing.assert_allclose(np.linalg.norm(refined.vertices, axis=1), 1.0, atol=1e-6)
    # the flag overrides the scene's bound: a tighter bound refines further
    code, tight, err = run(capsys, "refine", scene, "--max-error-px", 0.25, "-o", out)
    assert code == 0, err
    assert int(tight["faces_after"]) > int(rows["faces_after"])


def test_refine_a_mesh_file_onto_its_original_or_pn(tmp_path, capsys):
    coarse, fine = tmp_path / "coarse.ply", tmp_path / "fine.ply"
    io.save_mesh(Mesh(*_vf(sphere("icosahedron", level=1))), coarse)
    io.save_mesh(Mesh(*_vf(sphere("icosahedron", level=4))), fine)
    out = tmp_path / "out.ply"
    code, rows, err = run(capsys, "refine", coarse, "--original", fine, "-o", out)
    assert code == 0, err
    assert rows["surface"] == "original mesh (5120 faces)"
    assert rows["image"] == "512x512"  # the default scene's camera and image
    code, rows, err = run(capsys, "refine", coarse, "-o", out)
    assert code == 0, err
    assert rows["surface"] == "pn"
    assert topo.is_closed_manifold(io.load_mesh(out).faces)
    code, _, err = run(capsys, "refine", coarse, "--max-error-px", -1, "-o", out)
    assert code == 2 and "max_error_px must be > 0" in err


def _vf(mesh: Mesh):
    return mesh.vertices, mesh.faces
