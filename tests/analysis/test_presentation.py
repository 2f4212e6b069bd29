"""The charts, the recommendation and the reports take a value no vocabulary names (a new
shading mode, a new simplification backend) in their stride: a colour and words of its own,
never a KeyError at chart time."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from PIL import Image as PILImage

from meshlight.analysis import style
from meshlight.analysis.charts import make_charts
from meshlight.analysis.recommend import recommend
from meshlight.analysis.report import render_report
from meshlight.analysis.rows import METRICS
from meshlight.analysis.runner import run_task
from meshlight.analysis.study_spec import StudySpec
from meshlight.vocabulary import SHADINGS, SIMPLIFY_METHODS

STUDY = {
    "kind": "synthetic",
    "repeats": 1,
    "axes": {
        "base": ["icosahedron", "uv"],
        "level": [0, 1, 2, 3],
        "uv": [[4, 8], [8, 16]],
        "normals": ["uniform", "max"],
        "shading": ["flat", "gouraud", "phong"],
    },
}


def test_known_values_keep_their_colours_and_a_new_one_gets_its_own():
    assert [style.shading_color(s) for s in SHADINGS] == ["tab:red", "tab:blue", "tab:green"]
    assert [style.method_color(m) for m in SIMPLIFY_METHODS] == [
        "tab:red",
        "tab:blue",
        "tab:green",
    ]
    toon = style.shading_color("toon")
    assert toon in style.PALETTE and toon not in {style.shading_color(s) for s in SHADINGS}
    assert style.shading_color("toon") == toon  # stable
    assert [style.overlap_size(s) for s in SHADINGS] == [9.0, 6.0, 3.0]
    assert style.overlap_size("toon") >= 2.0


@pytest.fixture(scope="module")
def toon_rows():
    """The synthetic study's rows, its Phong rows repeated as a made-up shading "toon"."""
    spec = StudySpec.from_dict(STUDY, source="presentation-test")
    flat = [run_task(t.to_dict()).flat() for t in spec.rows()]
    toon = [
        {**r, "id": f"toon-{r['id']}", "shading": "toon", METRICS["rms"]: 0.5 * r[METRICS["rms"]]}
        for r in flat
        if r["shading"] == "phong"
    ]
    return spec, flat + toon


def test_charts_report_and_recommendation_take_a_new_shading_mode(toon_rows, tmp_path):
    spec, rows = toon_rows
    charts = make_charts(rows, tmp_path / "charts", tmp_path / "images")
    assert set(charts) == {"convergence", "sbc", "pareto", "silhouette"}
    for path in charts.values():
        with PILImage.open(path) as im:
            assert im.format == "PNG"
    # only "toon" rows (half the RMS error of their Phong twins) get below every other row
    rms = METRICS["rms"]
    limit = min(r[rms] for r in rows if r["shading"] != "toon")
    recs = recommend(rows, {"sbc": 1.0, "silhouette_px": 1e3, "rms": limit})
    [rec] = recs
    assert rec.n_measured == len(rows) and rec.best["shading"] == "toon"
    assert rec.n_meeting == sum(r[rms] < limit for r in rows) > 0
    assert ": use Toon shading, " in rec.describe()
    report = render_report(spec, rows, [], charts, recs, tmp_path)
    assert "toon shading drops below 0.5 %" in report or "toon shading stays above" in report
    assert "| toon |" in report  # in the table of rows
    # a UV sphere is named by its grid, never by a fractional "level" (rows.fineness)
    assert not re.search(r"level \d+\.\d", report)
    assert "flat shading stays above 0.5 % through UV 8 x 16, the finest measured" in report
    assert re.search(
        r"- uv: mean silhouette error [\d.]+ px at UV 4 x 8 to [\d.]+ px at UV 8", report
    )


def test_the_simplification_report_takes_a_new_backend(tmp_path):
    from meshlight.analysis.simplify_report import make_charts, render_report

    rows = []
    for method, seconds in (("fast", 0.01), ("quadric-x", 0.02)):
        for ratio, err in ((0.1, 2.0), (0.25, 1.0)):
            rows.append(
                {
                    "id": f"{method}-{ratio}",
                    "status": "ok",
                    "error": "",
                    "kind": "simplify",
                    "mesh": "bone.ply",
                    "method": method,
                    "ratio": ratio,
                    "input_faces": 3022,
                    "faces": int(3022 * ratio),
                    "seconds": seconds * ratio * 10,
                    "hausdorff_max_pct": err,
                    "hausdorff_mean_pct": err / 4,
                    "image_rms_255": 3 * err,
                    "silhouette_px": err / 2,
                }
            )
    charts = make_charts(rows, tmp_path / "charts")
    assert set(charts) == {"simplify_tradeoff"}
    text = render_report(rows, charts, Path(tmp_path), 60.0)
    assert "quadric-x" in text and "bone.ply: fast" in text


def test_chart_legends_sit_outside_the_data():
    """Twelve series a panel (3 shadings x 2 normals x plain / refined): every legend is
    drawn below the panels, never over a data area (the 0.5 % line runs low, the refined
    silhouettes too)."""
    from meshlight.analysis import charts
    from meshlight.analysis.figures import figure
    from meshlight.analysis.rows import primary_rows

    axes = {**STUDY["axes"], "refine_silhouette": ["none", 0.5]}
    spec = StudySpec.from_dict({**STUDY, "axes": axes}, source="legend-test")
    rows = primary_rows([run_task(t.to_dict()).flat() for t in spec.rows()])
    for draw, entries in (
        (charts._convergence, 12),
        (charts._sbc, 13),  # and the 0.5 % line
        (charts._silhouette, 7),  # one normals weighting: 3 shadings x 2 variants and theory
        (charts._pareto, 4),  # 3 shadings and the front
    ):
        fig = figure()
        assert draw(fig, rows)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        data = [ax for ax in fig.axes if ax.axison]
        assert legends and all(len(g.get_texts()) == entries for g in legends), draw.__name__
        for legend in legends:
            box = legend.get_window_extent(renderer)
            assert fig.bbox.contains(box.x0, box.y0) and fig.bbox.contains(box.x1, box.y1)
            for ax in data:
                assert not box.overlaps(ax.get_window_extent(renderer)), draw.__name__


def test_charts_drawn_side_by_side_are_the_charts_drawn_one_by_one(tmp_path, monkeypatch):
    from meshlight.analysis import figures

    def line(k):
        def draw(fig) -> bool:
            if k == 2:
                return False  # nothing to show: no file
            fig.subplots().plot([0, 1, 2], [0, k, 2 * k])
            return True

        return draw

    def charts(folder):
        folder.mkdir()
        return [(f"c{k}", folder / f"c{k}.png", line(k)) for k in range(4)]

    monkeypatch.setattr(figures, "_forks", lambda n: 1)
    serial = figures.draw_charts(charts(tmp_path / "serial"))
    monkeypatch.setattr(figures, "_forks", lambda n: min(2, n))
    forked = figures.draw_charts(charts(tmp_path / "forked"))
    assert list(serial) == list(forked) == ["c0", "c1", "c3"]
    for name in serial:
        assert serial[name].read_bytes() == forked[name].read_bytes()
    assert figures._shares([1.4, 0.6, 0.6, 0.45, 0.35], 2) == [[0, 4], [1, 2, 3]]

    def broken(fig) -> bool:
        raise RuntimeError("no such data")

    with pytest.raises(RuntimeError, match="no such data"):  # raised here, not lost in a child
        figures.draw_charts([("a", tmp_path / "a.png", line(1)), ("b", tmp_path / "b.png", broken)])
    assert not (tmp_path / "a.png").exists() and not (tmp_path / "b.png").exists()
