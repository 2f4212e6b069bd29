"""The study of a user's own mesh (``meshlight study --mesh``): rows, reference, metrics,
the fewest-faces recommendation, the report's images, resume, and the CLI's errors."""

from __future__ import annotations

import json

import pytest

import meshlight
from meshlight.analysis.mesh_report import recommend_mesh
from meshlight.analysis.mesh_study import MeshStudySpec, installed_methods, mesh_study
from meshlight.analysis.recommend import meets
from meshlight.analysis.rows import METRICS
from meshlight.errors import MeshlightError
from meshlight.io import save_mesh
from meshlight_cli.main import main


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    path = tmp_path_factory.mktemp("scan") / "ball.ply"
    save_mesh(meshlight.sphere("icosahedron", level=3), path)
    return path


def _spec(scan, **options):
    return MeshStudySpec.for_mesh(
        scan,
        {"image": {"width": 64, "height": 64}},
        fit=True,
        **{"ratios": (0.5, 0.1), "bounds_px": ("none", 0.5), "methods": ("fast",), **options},
    )


def test_the_rows_are_the_original_then_methods_ratios_and_bounds(scan):
    spec = _spec(scan, methods=installed_methods())
    rows = spec.rows()
    assert [r.id for r in rows[:3]] == ["000-original", "001-fast-0.5-none", "002-fast-0.5-0.5"]
    assert len(rows) == 1 + 4 * len(installed_methods())
    assert all(r.reference == rows[0].reference for r in rows)
    assert rows[0].reference["render"]["shading"] == "phong"
    assert rows[0].reference["image"]["samples"] == 4
    assert "simplify" not in rows[0].scene["mesh"]
    assert rows[2].scene["mesh"]["simplify"] == {"ratio": 0.5, "method": "fast"}
    assert rows[2].scene["mesh"]["refine_silhouette"] == {"max_error_px": 0.5}
    assert rows[2].scene["mesh"]["path"] == str(scan)
    # the camera is aimed at the mesh: target its centre, the eye 4 radii along +z
    assert rows[0].scene["camera"]["target"] == pytest.approx([0, 0, 0], abs=1e-12)
    assert rows[0].scene["camera"]["eye"] == pytest.approx([0, 0, 4])


def test_bad_mesh_study_input_is_one_line_naming_it(scan, tmp_path):
    with pytest.raises(MeshlightError, match="ratio: must lie in"):
        _spec(scan, ratios=(1.5,))
    with pytest.raises(MeshlightError, match="methods must be among fast, meshlab, igl"):
        _spec(scan, methods=("qem",))
    with pytest.raises(MeshlightError, match="nothing.ply"):
        MeshStudySpec.for_mesh(tmp_path / "nothing.ply")
    # repeated values made repeated rows (methods fast,fast: 21 rows for 11)
    for options, key in [({"methods": ("fast", "fast")}, "methods"),
                         ({"ratios": (0.5, 0.5)}, "ratios"),
                         ({"bounds_px": ("none", "none")}, "bounds_px")]:  # fmt: skip
        with pytest.raises(MeshlightError, match=rf"{key} repeat a value: "):
            _spec(scan, **options)
    # a NaN ppd (an edited study.json) failed every row instead
    with pytest.raises(MeshlightError, match="ppd must be a finite number > 0, got nan"):
        _spec(scan, ppd=float("nan"))
    with pytest.raises(MeshlightError, match="timeout must be a finite number > 0, got inf"):
        _spec(scan, timeout_s=float("inf"))
    # a NaN threshold was taken: every row then 'met' it
    with pytest.raises(MeshlightError, match="thresholds.sbc: must be finite, got nan"):
        _spec(scan, thresholds={"sbc": float("nan"), "silhouette_px": 0.5, "rms": 1.0})
    with pytest.raises(MeshlightError, match="thresholds.rms: must lie in"):
        _spec(scan, thresholds={"sbc": 0.005, "silhouette_px": 0.5, "rms": 0})


def test_a_mesh_study_recommends_the_fewest_faces_within_the_thresholds(scan, tmp_path):
    thresholds = {"sbc": 0.5, "silhouette_px": 0.5, "rms": 20.0}
    spec = _spec(scan, thresholds=thresholds)
    result = mesh_study(spec, tmp_path / "out", jobs=2)
    rows = [r.flat() for r in result.rows]
    assert [r["status"] for r in rows] == ["ok"] * 5
    original = rows[0]
    # against its own supersampled Phong render: only the shading mode and sampling differ;
    # one sample a pixel against 16 misplaces a straight edge by 1/4 px on average
    assert original["n_faces"] == 1280 and 0.2 < original[METRICS["silhouette"]] < 0.3
    assert rows[3]["n_faces"] < rows[1]["n_faces"] < 1280  # 10 % < 50 % < the original
    assert rows[4]["n_faces"] > rows[3]["n_faces"]  # refined along the silhouette
    assert rows[4][METRICS["silhouette"]] < rows[3][METRICS["silhouette"]]
    best = recommend_mesh(rows, thresholds)
    good = [r for r in rows if meets(r, thresholds)]
    assert best is not None and best["n_faces"] == min(r["n_faces"] for r in good)
    stored = json.loads(result.json_path.read_text())["recommendation"]
    assert stored["id"] == best["id"]
    report = result.report_path.read_text()
    assert "## Recommendation: the fewest faces this view needs" in report
    assert f"({best['n_faces']} faces)" in report
    assert set(result.charts) == {"errors_vs_faces", "images"}
    images = tmp_path / "out" / "images"
    assert (images / "000-original-reference.png").exists()
    assert (images / "004-fast-0.1-0.5-error.png").exists()


def test_cli_mesh_study_runs_resumes_and_refuses_tessellation_flags(scan, tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["study", "--mesh", str(scan), "--size", "48", "--simplify", "0.25", "--no-images",
            "--refine-silhouette", "none", "--methods", "fast", "--out", str(out)]  # fmt: skip
    assert main([*argv, "--recommend", "--rms", "1000", "--sbc", "100"]) == 0
    text = capsys.readouterr().out
    assert "rows: 2 ok, 0 failed" in text
    assert "fewest faces within the thresholds: fast at 25 % of the faces" in text
    (out / "rows" / "001-fast-0.25-none.json").unlink()
    assert main(["study", "--resume", str(out)]) == 0
    assert "rows: 2 ok, 0 failed" in capsys.readouterr().out
    assert main(["study", "--mesh", str(scan), "--level", "1", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--level is for tessellation studies" in err and len(err.strip().splitlines()) == 1
    # an empty list was every installed backend
    assert main(["study", "--mesh", str(scan), "--methods", "", "--out", str(tmp_path / "y")]) == 2
    assert "--methods: name at least one of fast, meshlab, igl" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()


def test_the_errors_chart_of_rows_without_any_error_draws_no_empty_legend():
    """A mesh every simplification leaves as it is (one triangle) has no error above 0 to
    plot: matplotlib's 'No artists with labels found to put in legend' reached stderr."""
    import warnings

    pytest.importorskip("matplotlib")
    from meshlight.analysis.mesh_report import _errors_chart
    from meshlight.analysis.rows import DEFAULT_THRESHOLDS, THRESHOLDS

    zero = {METRICS[t.metric]: 0.0 for t in THRESHOLDS}
    rows = [{"method": m, "refine_silhouette": None, "n_faces": 1, **zero} for m in (None, "fast")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = _errors_chart(rows, DEFAULT_THRESHOLDS)
    assert fig is not None and fig.axes[0].get_legend() is None
