"""``meshlight info`` and ``meshlight normals`` end to end through main()."""

import json

import numpy as np
import pytest

from meshlight.geometry.quality import quality
from meshlight.geometry.sphere import sphere
from meshlight.io import load_mesh
from meshlight_cli.info import parse_sphere_spec
from meshlight_cli.main import main


def test_info_table_is_aligned(capsys):
    assert main(["info", "octahedron:0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = dict(line.split(None, 1) for line in lines)
    assert rows["name"] == "octahedron-L0"
    assert rows["euler_characteristic"] == "2" and rows["watertight"] == "yes"
    assert rows["angle_min_deg"] == "60" and rows["face_area_ratio"] == "1"
    starts = {len(line) - len(line.split(None, 1)[1]) for line in lines}
    assert len(starts) == 1  # every value starts in the same column


def test_info_json_equals_the_report(capsys):
    assert main(["info", "icosahedron:2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    expected = quality(sphere("icosahedron", level=2))
    assert report.keys() == expected.keys()
    assert report["faces"] == 320
    for key, value in expected.items():
        if isinstance(value, float):
            assert report[key] == pytest.approx(value, rel=1e-15), key
        else:
            assert report[key] == value, key


@pytest.mark.parametrize(
    "spec, kwargs",
    [
        ("icosahedron:3", {"base": "icosahedron", "level": 3}),
        ("octahedron:f5", {"base": "octahedron", "frequency": 5}),
        ("tetrahedron", {"base": "tetrahedron", "level": 0}),
        ("uv:16x32", {"base": "uv", "stacks": 16, "slices": 32}),
        ("uv", {"base": "uv"}),
        ("bunny.ply", None),
    ],
)
def test_sphere_specs(spec, kwargs):
    assert parse_sphere_spec(spec) == kwargs


def test_info_on_a_file_and_bad_inputs(tmp_path, capsys):
    out = tmp_path / "s.off"
    assert main(["normals", "octahedron:f5", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["info", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["faces"] == 200 and "sphere_radius" not in report  # a file has no surface
    assert main(["info", "uv:16by32"]) == 2
    assert "sphere spec 'uv:16by32'" in capsys.readouterr().err
    assert main(["info", str(tmp_path / "missing.obj")]) == 1
    assert "no such mesh file" in capsys.readouterr().err


def test_normals_writes_the_mesh_and_a_summary(tmp_path, capsys):
    out = tmp_path / "ico.ply"
    assert main(["normals", "icosahedron:2", "--weighting", "max", "-o", str(out)]) == 0
    summary = capsys.readouterr().out.strip().splitlines()
    assert len(summary) == 1
    assert summary[0].startswith("icosahedron-L2: 162 normals (max, per vertex)")
    assert "fallback normals: 0" in summary[0] and str(out) in summary[0]
    m = load_mesh(out)
    np.testing.assert_allclose(m.normals, m.vertices, atol=1e-12)  # Max: exact on the sphere


@pytest.mark.parametrize("ext", ["stl", "off"])
def test_normals_warns_when_the_format_holds_no_normals(tmp_path, capsys, ext):
    """'162 normals ... -> n.stl' was printed and the file held none of them, silently."""
    out = tmp_path / f"n.{ext}"
    assert main(["normals", "icosahedron:2", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    words = "holds no vertex normals, so the file has none of the 162 computed; write them to"
    assert err == f"warning: {out}: {ext.upper()} {words} .obj, .ply or .glb\n"
    assert load_mesh(out).n_faces == 320


def test_normals_with_crease_and_fallback_count(tmp_path, capsys):
    src = tmp_path / "fold.obj"  # vertex 1 shared by two opposite faces: the normals cancel
    src.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 3 2 1\nf 2 4 3\n")
    out = tmp_path / "fold_out.obj"
    assert main(["normals", str(src), "-w", "uniform", "--crease-angle", "30", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "split at creases" in captured.out
    assert "fallback normals: 0" in captured.out  # split at the fold, nothing cancels
    assert main(["normals", str(src), "-w", "uniform", "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert "fallback normals: 1" in captured.out  # vertex 0: its only two faces cancel
    assert "warning:" in captured.err and "1 of 4" in captured.err


def test_normals_file_weighting_needs_file_normals(tmp_path, capsys):
    src = tmp_path / "plain.off"
    assert main(["normals", "tetrahedron:1", "-o", str(src)]) == 0
    capsys.readouterr()
    assert main(["normals", str(src), "-w", "file", "-o", str(tmp_path / "x.obj")]) == 1
    assert "file has no normals" in capsys.readouterr().err
    assert not (tmp_path / "x.obj").exists()


def test_normals_file_weighting_keeps_the_file_normals(tmp_path, capsys):
    src, out = tmp_path / "in.ply", tmp_path / "out.obj"
    assert main(["normals", "octahedron:f3", "-w", "angle", "-o", str(src)]) == 0
    stored = load_mesh(src).normals
    capsys.readouterr()
    assert main(["normals", str(src), "-w", "file", "-o", str(out)]) == 0
    assert "(file, per vertex)" in capsys.readouterr().out
    np.testing.assert_array_equal(load_mesh(out).normals, stored)  # not recomputed
    assert not np.allclose(stored, load_mesh(out).vertices)  # angle-weighted, not exact


def test_info_shows_what_is_wrong_with_the_uv_sphere(capsys):
    assert main(["info", "uv:16x32", "--json"]) == 0
    uv = json.loads(capsys.readouterr().out)
    assert main(["info", "icosahedron:3", "--json"]) == 0
    ico = json.loads(capsys.readouterr().out)
    assert uv["valence_max"] == 32 and ico["valence_max"] == 6
    assert uv["face_area_ratio"] > 5 > 1.5 > ico["face_area_ratio"]
    assert uv["angle_min_deg"] < 12 < 50 < ico["angle_min_deg"]


def test_help_and_version_list_the_commands(capsys):
    import subprocess
    import sys

    import meshlight

    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    for command in ("subdivide", "normals", "info"):
        assert f"    {command}" in text
    run = subprocess.run(
        [sys.executable, "-m", "meshlight", "--version"], capture_output=True, text=True
    )
    assert run.returncode == 0 and run.stdout.strip() == f"meshlight {meshlight.__version__}"


def test_info_sphere_radius_gives_a_file_the_sphere_metrics(tmp_path, capsys):
    path = tmp_path / "ico.obj"  # OBJ keeps 17 digits: the same mesh as the spec
    assert main(["subdivide", "icosahedron", "--level", "2", "--radius", "2", "-o", str(path)]) == 0
    capsys.readouterr()
    assert main(["info", str(path), "--sphere-radius", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    expected = quality(sphere("icosahedron", level=2, radius=2.0))
    for key in ("sphere_deviation_faces", "area_deficit", "normal_error_uniform_max_deg"):
        assert report[key] == pytest.approx(expected[key], rel=1e-9), key
    assert main(["info", str(path), "--sphere-radius", "0"]) == 2
    assert "--sphere-radius must be a finite number > 0" in capsys.readouterr().err


@pytest.mark.parametrize("angle", ["400", "-1", "nan"])
def test_a_crease_angle_out_of_range_is_a_usage_error(tmp_path, capsys, angle):
    """It said 'crease angle must be a number of degrees in [0, 180], got 400.0' and exited
    1, as for a file's bad contents; the flag's value is the command line's error."""
    out = tmp_path / "n.ply"
    assert main(["normals", "octahedron:1", "--crease-angle", angle, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: normals: --crease-angle must be a number of degrees in [0, 180]")
    assert not out.exists()


@pytest.mark.parametrize(
    "spec, words",
    [("uv:1x8", "stacks must be >= 2, got 1"), ("uv:4x2", "slices must be >= 3, got 2"),
     ("octahedron:f0", "frequency must be >= 1, got 0")],
)  # fmt: skip
def test_a_sphere_spec_below_its_least_counts_is_a_usage_error(capsys, spec, words):
    """'info uv:1x8' said 'sphere: stacks must be >= 2, got 1' and exited 1 where
    'info icosahedron:-1' exits 2: both are what the spec cannot take."""
    assert main(["info", spec]) == 2
    assert f"error: sphere spec '{spec}': {words}; write e.g." in capsys.readouterr().err
