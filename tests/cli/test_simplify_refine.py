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
    dev_mean, dev_max = float(rows["normal_dev_mean_deg"]), float(rows["normal_dev_max_deg"])
    assert 0.0 < dev_mean <= dev_max < 45.0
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
    assert code == 1  # runtime: the mesh cannot take the method
    assert err.startswith("error: ") and "edge-manifold" in err and "method='fast'" in err
    code, _, err = run(capsys, "simplify", ball_file, "--faces", 5000, "-o", tmp_path / "x.ply")
    assert code == 1 and "more than the mesh's 1280 faces" in err
    # a target out of its range is the flag's usage error (it exited 1, as the one above)
    bad = [("--ratio", 1.5, "--ratio must lie in (0, 1], got 1.5"),
           ("--ratio", "nan", "--ratio must lie in (0, 1], got nan"),
           ("--faces", 0, "--faces must be a positive integer, got 0")]  # fmt: skip
    for flag, value, words in bad:
        code, _, err = run(capsys, "simplify", ball_file, flag, value, "-o", tmp_path / "x.ply")
        assert code == 2 and f"error: simplify: {words}" in err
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


def test_refine_of_a_scene_of_objects_says_what_it_takes(tmp_path, capsys):
    """It said "objects: give [mesh] (one object) or [[objects]], not both" of a scene that
    gave only [[objects]] (refine set mesh.refine_silhouette on it)."""
    scene = tmp_path / "objects.toml"
    scene.write_text("[[objects]]\nmesh = { sphere = { level = 1 } }\n")
    assert main(["refine", str(scene), "-o", str(tmp_path / "r.ply")]) == 2
    err = capsys.readouterr().err
    assert "objects.toml has [[objects]]; refine takes a scene of one [mesh]" in err
    assert "not both" not in err and not (tmp_path / "r.ply").exists()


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
    assert code == 2 and "--max-error-px must be > 0" in err


def _vf(mesh: Mesh):
    return mesh.vertices, mesh.faces


def test_refine_a_mesh_file_for_a_scenes_camera(tmp_path, capsys):
    coarse = tmp_path / "coarse.ply"
    io.save_mesh(Mesh(*_vf(sphere("icosahedron", level=1))), coarse)
    scene = tmp_path / "side.toml"
    scene.write_text(
        "[camera]\neye = [4.0, 0.0, 0.0]\n[image]\nwidth = 300\nheight = 200\n"
        "[mesh]\nrefine_silhouette = { max_error_px = 2.0 }\n"
    )
    out = tmp_path / "out.ply"
    code, rows, err = run(capsys, "refine", coarse, "--scene", scene, "-o", out)
    assert code == 0, err
    assert (rows["image"], rows["max_error_px"], rows["surface"]) == ("300x200", "2.0", "pn")
    # the refined band is the outline seen from +x: new vertices near its plane of tangency
    # x = 1/4 (median 0.18 off it), not the default camera's z = 1/4 (median 0.61 off that)
    V = io.load_mesh(out).vertices[42:]
    assert len(V) > 0
    here, default = np.median(np.abs(V[:, 0] - 0.25)), np.median(np.abs(V[:, 2] - 0.25))
    assert here < 0.5 * default
    code, _, err = run(capsys, "refine", scene, "--scene", scene, "-o", out)
    assert code == 2 and "--scene only applies to a mesh input" in err
    # named so even with a range error too (that was checked first and named instead)
    code, _, err = run(capsys, "refine", scene, "--scene", scene, "--max-faces", 0, "-o", out)
    assert code == 2 and "--scene only applies to a mesh input" in err


# ------------------------------------------------- `meshlight shade` runs these scenes


def _shade(capsys, path, tmp_path):
    from meshlight.renderer.image import Image

    out = tmp_path / f"{path.stem}.npy"
    code = main(["shade", str(path), "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    return Image.load(out)


def test_shade_refines_a_sphere_scene_for_its_own_camera(tmp_path, capsys):
    from meshlight.analysis.metrics import silhouette_error
    from meshlight.assembly import prepare_mesh
    from meshlight.camera import CameraMatrices
    from meshlight.renderer.reference import SphereOutline
    from meshlight.scene import Scene

    body = '[camera]\neye = [4.0, 1.0, 0.0]\n[mesh]\nsphere = { base = "icosahedron", level = 1 }\n'
    plain, refined = tmp_path / "plain.toml", tmp_path / "refined.toml"
    plain.write_text(body)
    refined.write_text(body + "refine_silhouette = { max_error_px = 0.5 }\n")
    scene = Scene.from_toml(refined)
    cam = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    outline = SphereOutline(camera=cam, center=np.zeros(3), radius=1.0)
    before = silhouette_error(_shade(capsys, plain, tmp_path).mask, outline)
    after = silhouette_error(_shade(capsys, refined, tmp_path).mask, outline)
    assert before["silhouette_max_px"] > 5.0  # icosahedron level 1: 13 px at 512 x 512
    assert after["silhouette_max_px"] <= 0.5
    # refined for this camera only: seen from the default camera the outline is still coarse
    from meshlight.assembly import render

    mesh = prepare_mesh(scene)
    front = Scene()
    cam0 = CameraMatrices.from_camera(front.camera, front.image.width, front.image.height)
    other = silhouette_error(
        render(front, mesh).mask, SphereOutline(camera=cam0, center=np.zeros(3), radius=1.0)
    )
    assert other["silhouette_max_px"] > 2.0


def test_shade_a_simplified_scan_refined_onto_its_original(tmp_path, capsys):
    """Issue 5's scan target through the user's path: a scene file with mesh.simplify (5 %)
    and mesh.refine_silhouette, rendered by `meshlight shade`."""
    from meshlight.analysis.metrics import coverage_difference
    from meshlight.analysis.simplify_rows import framing_scene
    from meshlight.data import sample_path

    bunny = sample_path("mesh/bunny")
    cam = framing_scene(io.load_mesh(bunny)).camera
    head = (
        f"[camera]\neye = {list(cam.eye)}\ntarget = {list(cam.target)}\n"
        f'[mesh]\npath = "{bunny.as_posix()}"\nnormals = "area"\n'
    )
    scenes = {
        "original": head,
        "coarse": head + "simplify = { ratio = 0.05 }\n",
        "refined": head
        + "simplify = { ratio = 0.05 }\nrefine_silhouette = { max_error_px = 0.5 }\n",
    }
    masks = {}
    for name, text in scenes.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        masks[name] = _shade(capsys, path, tmp_path).mask
    before = coverage_difference(masks["coarse"], masks["original"])["silhouette_mean_px"]
    after = coverage_difference(masks["refined"], masks["original"])["silhouette_mean_px"]
    assert after <= 0.5 * before


# ----------------------------------------------------------------- the study from the CLI


def test_simplify_study_flag_checks_its_arguments(tmp_path, capsys, ball_file):
    code, _, err = run(capsys, "simplify", "--study", tmp_path / "s", "--faces", 10)
    assert code == 2 and "--study DIR runs the study; it takes no MESH" in err
    code, _, err = run(capsys, "simplify", ball_file, "--ratio", 0.5, "--quick", "-o", "x.ply")
    assert code == 2 and "--quick applies to --study only" in err
    code, _, err = run(capsys, "simplify", ball_file, "-o", tmp_path / "x.ply")
    assert code == 2 and "give a target, --faces N or --ratio R" in err
    code, _, err = run(capsys, "simplify")
    assert code == 2 and "give MESH and -o OUT (or --study DIR)" in err
    code, _, err = run(capsys, "simplify", "--study", tmp_path / "s", "--timeout", 0)
    assert code == 2 and "--timeout must be > 0" in err
    code, _, err = run(capsys, "simplify", "--study", tmp_path / "s", "--resume", "--quick")
    assert code == 2 and "--resume takes the study from DIR" in err
    code, _, err = run(capsys, "simplify", ball_file, "--ratio", 0.5, "--resume", "-o", "x.ply")
    assert code == 2 and "--resume applies to --study only" in err


def test_simplify_study_keeps_its_rows_and_resumes(tmp_path, capsys, monkeypatch):
    import meshlight.analysis.simplify_study as study
    from meshlight.analysis.runner import load_rows

    rows = [{"kind": "uniform_sphere", "level": 1}, {"kind": "uniform_sphere", "level": 2}]
    monkeypatch.setattr(study, "quick_tasks", lambda: rows)
    out = tmp_path / "study"
    code, printed, err = run(capsys, "simplify", "--study", out, "--quick", "--jobs", 2)
    assert code == 0, err
    assert (printed["rows"], printed["failed"], printed["missing"]) == ("2", "0", "0")
    first = {r.id: r for r in load_rows(out)}
    assert sorted(first) == ["000-uniform_sphere", "001-uniform_sphere"]
    code, _, err = run(capsys, "simplify", "--study", out, "--quick")
    assert code == 1 and f"meshlight simplify --study {out} --resume" in err  # not overwritten
    (out / "rows" / "001-uniform_sphere.json").unlink()
    code, printed, err = run(capsys, "simplify", "--study", out, "--resume")
    assert code == 0, err
    assert (printed["rows"], printed["failed"]) == ("2", "0")
    again = {r.id: r for r in load_rows(out)}
    assert again["000-uniform_sphere"].pid == first["000-uniform_sphere"].pid  # kept
    assert again["001-uniform_sphere"].values == first["001-uniform_sphere"].values


def test_simplify_study_runs_rows_under_a_time_limit(tmp_path, capsys, monkeypatch):
    import meshlight.analysis.simplify_study as study

    # --quick, cut to one row that takes seconds (meshlab on 82k faces), under 0.2 s
    row = {"kind": "simplify", "mesh": "sphere:icosahedron:6", "method": "meshlab", "ratio": 0.1}
    monkeypatch.setattr(study, "quick_tasks", lambda: [row])
    out = tmp_path / "study"
    code, rows, err = run(capsys, "simplify", "--study", out, "--quick", "--timeout", 0.2)
    assert code == 0, err
    assert (rows["rows"], rows["failed"]) == ("1", "1")
    assert rows["report"] == str((out / "report.md").resolve())
    assert "000-simplify: timeout: passed its time limit of 0.2 s" in err
    report = (out / "report.md").read_text()
    assert "0 rows measured, 1 failed" in report and "`000-simplify`: timeout" in report
    import csv

    with open(out / "results.csv", newline="") as f:
        (stored,) = csv.DictReader(f)
    assert (stored["id"], stored["status"], stored["method"]) == (
        "000-simplify",
        "timeout",
        "meshlab",
    )
