"""--json on every command that reports figures: stdout is one JSON object (progress and
warnings on stderr), with the same figures as the text report, unrounded."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import meshlight
from meshlight_cli.main import main


def run_json(argv, capsys) -> dict:
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)  # the whole of stdout parses


def text_rows(argv, capsys) -> dict:
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    return dict(line.split(": ", 1) for line in lines)


def test_subdivide(tmp_path, capsys):
    argv = ["subdivide", "icosahedron", "--level", "2", "-o", str(tmp_path / "s.ply")]
    report = run_json(argv, capsys)
    assert report == {"mesh": report["mesh"], "V": 162, "E": 480, "F": 320,
                      "euler_characteristic": 2, "output": str(tmp_path / "s.ply")}  # fmt: skip
    assert {k: str(v) for k, v in report.items()} == text_rows(argv, capsys)


def test_normals(tmp_path, capsys):
    argv = ["normals", "octahedron:1", "-w", "area", "-o", str(tmp_path / "n.obj")]
    report = run_json(argv, capsys)
    saved = meshlight.load_mesh(tmp_path / "n.obj")
    assert report["normals"] == len(saved.normals) == report["vertices"] == 18
    assert report["faces"] == 32 and report["per_vertex"] is True
    assert report["weighting"] == "area" and report["fallback_normals"] == 0


def test_refine(tmp_path, capsys):
    coarse = tmp_path / "c.ply"
    meshlight.save_mesh(meshlight.sphere("icosahedron", level=1), coarse)
    argv = ["refine", str(coarse), "--max-error-px", "1", "-o", str(tmp_path / "r.ply")]
    report = run_json(argv, capsys)
    assert report["faces_before"] == 80 < report["faces_after"]
    assert report["faces_after"] == meshlight.load_mesh(tmp_path / "r.ply").n_faces
    assert {k: str(v) for k, v in report.items()} == text_rows(argv, capsys)


def test_simplify(tmp_path, capsys):
    pytest.importorskip("igl")
    pytest.importorskip("fast_simplification")
    ball = tmp_path / "b.ply"
    meshlight.save_mesh(meshlight.sphere("icosahedron", level=3), ball)
    argv = ["simplify", str(ball), "--ratio", "0.25", "-o", str(tmp_path / "s.ply")]
    report = run_json(argv, capsys)
    text = text_rows(argv, capsys)
    assert report["input_faces"] == 1280 and report["achieved_faces"] == int(text["achieved_faces"])
    for key in ("hausdorff_max", "hausdorff_mean_pct", "normal_dev_max_deg", "seconds"):
        assert isinstance(report[key], float)  # numbers, not the text's rounded strings
    assert f"{report['hausdorff_max']:.6g}" == text["hausdorff_max"]
    assert np.isclose(report["hausdorff_max_pct"], float(text["hausdorff_max_pct"]), rtol=1e-5)


def test_study(tmp_path, capsys):
    scene = Path(__file__).resolve().parents[2] / "data" / "scenes" / "default.toml"
    argv = ["study", "--scene", str(scene), "--base", "icosahedron", "--level", "0,1",
            "--shading", "gouraud", "--size", "32", "--repeats", "1", "--no-images",
            "--out", str(tmp_path / "s"), "--recommend"]  # fmt: skip
    report = run_json(argv, capsys)
    assert (report["rows"], report["ok"], report["failed"], report["failures"]) == (2, 2, 0, [])
    assert Path(report["table"]).is_file() and Path(report["report"]).is_file()
    assert report["recommendation"] and "best" in report["recommendation"][0]
    assert "a tie goes to the configuration with fewer faces" in report["rule"]


def test_mesh_study(tmp_path, capsys):
    """``study --mesh`` took --json and printed its text lines anyway."""
    pytest.importorskip("fast_simplification")
    ball = tmp_path / "b.ply"
    meshlight.save_mesh(meshlight.sphere("icosahedron", level=2), ball)
    argv = ["study", "--mesh", str(ball), "--size", "32", "--simplify", "0.5", "--no-images",
            "--refine-silhouette", "none", "--methods", "fast", "--repeats", "1", "--out",
            str(tmp_path / "m"), "--recommend", "--rms", "1000", "--sbc", "100"]  # fmt: skip
    report = run_json(argv, capsys)
    assert (report["rows"], report["ok"], report["failed"], report["failures"]) == (2, 2, 0, [])
    assert Path(report["table"]).is_file() and Path(report["report"]).is_file()
    assert report["recommendation"]["n_faces"] == 160 and report["recommendation"]["method"]
    assert report["recommendation_words"] == "fast at 50 % of the faces (160 faces)"
    # its summary was a copy of the other studies' without the page and the failures'
    # parameters; now it is that summary, its own recommendation added
    assert set(report) == {"rows", "ok", "failed", "failures", "table", "json", "charts",
                           "report", "page", "recommendation", "recommendation_words"}  # fmt: skip
    late = ["--timeout", "1e-9", "--out", str(tmp_path / "late")]
    report = run_json([*argv[: argv.index("--out")], *late], capsys)
    assert report["failed"] == 2 and all(f["status"] == "timeout" for f in report["failures"])
    params = [f["params"] for f in report["failures"]]
    assert params[1] == {"method": "fast", "ratio": 0.5, "refine_silhouette": None}
