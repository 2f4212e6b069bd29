"""The study spec, the runner (resume, failures, tables) and the report, on synthetic rows."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from meshlight.analysis import study_spec
from meshlight.analysis.measure import sphere_counts
from meshlight.analysis.recommend import meets, recommend
from meshlight.analysis.rows import METRICS, comparable
from meshlight.analysis.runner import clear, load_rows, run_task
from meshlight.analysis.study import study
from meshlight.analysis.study_spec import StudySpec, row_hash
from meshlight.errors import MeshlightError, MeshlightWarning
from meshlight.scene import Scene

SYNTHETIC = """
version = 1
name = "synthetic"
kind = "synthetic"
repeats = 1
timeout = 20
[axes]
base = ["icosahedron", "uv"]
level = [0, 1, 2]
uv = [[4, 8], [8, 16]]
normals = ["uniform", "max"]
shading = ["flat", "gouraud", "phong"]
[synthetic]
sleep = 0.0
fail_level = 1
"""


def _spec(tmp_path, text=SYNTHETIC, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return StudySpec.from_toml(path)


# ---- the spec ------------------------------------------------------------------------------------
def test_rows_are_the_product_of_the_axes(tmp_path):
    spec = _spec(tmp_path)
    rows = spec.rows()
    # (3 levels + 2 uv) x 2 normals x 3 shadings
    assert len(rows) == 5 * 2 * 3
    assert [r.index for r in rows] == list(range(30))
    first = rows[0]
    assert first.params["base"] == "icosahedron" and first.params["level"] == 0
    assert first.scene["mesh"]["sphere"] == {"base": "icosahedron", "level": 0}
    assert first.scene["render"]["shading"] == "flat"
    uv = [r for r in rows if r.params["base"] == "uv"]
    assert {(r.params["stacks"], r.params["slices"]) for r in uv} == {(4, 8), (8, 16)}
    assert all(r.params["level"] is None for r in uv)
    assert uv[0].scene["mesh"]["sphere"] == {"base": "uv", "stacks": 4, "slices": 8}


def test_row_ids_are_stable_and_depend_only_on_the_configuration(tmp_path):
    a = _spec(tmp_path).rows()
    b = _spec(tmp_path, SYNTHETIC.replace("repeats = 1", "repeats = 5"), "b.toml").rows()
    assert [r.id for r in a] == [r.id for r in b]  # repeats change the measurement only
    assert len({r.id for r in a}) == len(a)
    r = a[3]
    assert r.id == row_hash("synthetic", r.scene, r.params["ppd"], r.synthetic)


def test_dotted_free_axis_sets_the_scene_key(tmp_path):
    text = SYNTHETIC.replace(
        'shading = ["flat", "gouraud", "phong"]',
        'shading = ["phong"]\n"material.shininess" = [10.0, 40.0]',
    )
    spec = _spec(tmp_path, text, "f.toml")
    rows = spec.rows()
    assert len(rows) == 5 * 2 * 2
    assert {r.scene["material"]["shininess"] for r in rows} == {10.0, 40.0}
    assert rows[0].params["axis:material.shininess"] == 10.0


@pytest.mark.parametrize(
    "text, words",
    [
        ("bogus = 1", "bogus: unknown key. Valid keys here: version, name"),
        ("nmae = 'x'", "nmae: unknown key (did you mean 'name'?)"),
        ("[axes]\nlevels = [1]", "axes.levels"),
        ("[axes]\nlevel = [1]\nfrequency = [2]", "not both"),
        ("[axes]\nshading = ['toon']", 'axes.shading: must be one of "flat"'),
        ("[axes]\nlevel = [-1]", "axes.level: must lie in [0, 12], got -1"),
        ("[axes]\nbase = ['uv']\nuv = [[1, 8]]", "axes.uv: stacks must lie in [2, 4096], got 1"),
        ("[axes]\nnormals = ['file']", 'axes.normals: "file" needs mesh.path'),
        ("[axes]\nsize = [0]", "axes.size: must lie in [1, 16384], got 0"),
        ("[axes]\nlevel = [1, 1]", "repeats a value"),
        ("repeats = 0", "repeats: must lie in [1, inf), got 0"),
        ("timeout = 'long'", "timeout: must be a number, got 'long'"),
        ("[thresholds]\nsbc = -1", "thresholds.sbc"),
        ("[thresholds]\nsbk = 1", "thresholds.sbk: unknown key (did you mean 'sbc'?)"),
        ("kind = 'render'\n[synthetic]\nsleep = 1", "only allowed with kind"),
        ("scene_file = 'nope.toml'", "scene_file: 'nope.toml' does not exist"),
        ("[scene.mesh]\npath = 'bunny.ply'", "scene.mesh.path: not supported"),
        ("[scene.material]\nshininess = 500.0", "material.shininess"),
        ("[axes]\n'material.shininess' = [1.0, 200.0]", "axes.material.shininess: must lie in"),
        ("kind = 'synthetic'\n[synthetic]\nsleep = -1", "synthetic.sleep: must lie in [0, inf)"),
        ("[axes]\n'camera' = [1]", "axes.camera: unknown key"),
        ("[axes]\nrefine_silhouette = [0.0]", "axes.refine_silhouette"),
        ("[axes]\nrefine_silhouette = ['off']", "axes.refine_silhouette"),
        ("[axes]\nsimplify = [1.5]", "axes.simplify"),
        ("[axes]\nsimplify = ['none', 'none']", "repeats a value"),
        ("[scene.mesh]\nsimplify = { faces = 100 }", "as a ratio"),
    ],
)
def test_bad_study_files_name_the_key_and_file(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(MeshlightError) as info:
        StudySpec.from_toml(path)
    assert words in str(info.value)
    assert "bad.toml" in str(info.value)


def test_default_study_file_is_valid():
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    spec = StudySpec.from_toml(repo / "data" / "studies" / "default.toml")
    assert spec.kind == "render"
    shadings = {r.params["shading"] for r in spec.rows()}
    assert shadings == {"flat", "gouraud", "phong"}


def test_sphere_counts_hand_values():
    from meshlight.geometry.sphere import predict_sphere

    p = dict(base="icosahedron", level=2, frequency=None, stacks=None, slices=None)
    assert sphere_counts(p) == (162, 480, 320)
    p = dict(base="tetrahedron", level=None, frequency=3, stacks=None, slices=None)
    assert sphere_counts(p) == (20, 54, 36)
    p = dict(base="uv", level=None, frequency=None, stacks=4, slices=8)
    # 8 slices x (2 pole fans + 2 quad bands of 2 triangles): 48 faces, 2 + 3 * 8 vertices
    assert sphere_counts(p) == (26, 72, 48)
    predicted = predict_sphere("uv", stacks=4, slices=8)  # the geometry's own counts
    assert (predicted.V, predicted.E, predicted.F) == (26, 72, 48)


# ---- the runner ----------------------------------------------------------------------------
def test_study_writes_every_row_tables_and_report(tmp_path):
    spec = _spec(tmp_path)
    seen = []
    result = study(spec, tmp_path / "out", jobs=2, progress=lambda d, t: seen.append((d, t)))
    out = tmp_path / "out"
    assert seen[0] == (0, 30) and seen[-1] == (30, 30)
    assert [d for d, _ in seen] == list(range(31))
    assert len(list((out / "rows").glob("*.json"))) == 30
    assert [r.index for r in result.rows] == list(range(30))
    assert result.missing == []
    # the failing level is recorded with its message; the others completed
    failed = result.failures
    assert len(failed) == 2 * 3 and all(r.params["level"] == 1 for r in failed)
    assert all("synthetic failure at level 1" in r.error for r in failed)
    assert all(r.ok for r in result.rows if r.params["level"] != 1)
    # CSV and JSON agree with the row files
    with open(result.csv_path) as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 30
    assert table[0]["id"] == result.rows[0].id
    assert float(table[0][METRICS["rms"]]) == result.rows[0].values[METRICS["rms"]]
    data = json.loads(result.json_path.read_text())
    assert len(data["rows"]) == 30 and len(data["failures"]) == 6
    report = result.report_path.read_text()
    assert "## Failures" in report and "synthetic failure at level 1" in report
    # the findings read the synthetic laws back (flat order 1, Phong 2, silhouette 4x per
    # level, here across the failed level 1)
    assert "icosahedron, max normals, RMS order: flat 1.00 (theory 1: as theory says)" in report
    assert "phong 2.00 (theory 2: as theory says)" in report
    assert "icosahedron: mean silhouette error 40.54 px at level 0 to 2.61 px at level 2" in report
    assert "each level (4 times the faces) divides it by 3.9 (theory: 4)" in report
    for name in ("convergence", "sbc", "pareto", "silhouette"):
        assert result.charts[name].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"charts/{name}.png" in report


def test_resume_computes_only_missing_and_failed_rows(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    first = study(spec, out, jobs=1)
    ok_before = {r.id: r for r in load_rows(out) if r.ok}
    # drop two finished rows as if the study had been interrupted
    gone = list(ok_before)[:2]
    for i in gone:
        (out / "rows" / f"{i}.json").unlink()
    calls = []
    second = study(None, out, resume=True, progress=lambda d, t: calls.append(d))
    assert calls[0] == 30 - 2 - 6  # finished rows count as done from the start
    after = {r.id: r for r in load_rows(out)}
    for i, r in ok_before.items():
        if i not in gone:
            assert after[i].pid == r.pid  # not recomputed
    assert comparable([r.flat() for r in second.rows]) == comparable([r.flat() for r in first.rows])


def test_resume_takes_rows_recorded_under_an_older_versions_ids(tmp_path):
    """Rows recorded by a version that made other ids (its scenes had fewer keys) are the
    rows of the same index and parameters: resume renames them (and their images) and
    computes none of them again, with a warning saying so."""
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    study(spec, out, jobs=1)
    before = {r.index: r for r in load_rows(out)}
    for r in before.values():  # as an older version would have named them
        old = f"{r.index:016x}"
        record = json.loads((out / "rows" / f"{r.id}.json").read_text())
        (out / "rows" / f"{r.id}.json").unlink()
        (out / "rows" / f"{old}.json").write_text(json.dumps({**record, "id": old}))
    (out / "images").mkdir(exist_ok=True)
    (out / "images" / f"{3:016x}-bands.png").write_bytes(b"png")
    calls = []
    with pytest.warns(MeshlightWarning, match="30 recorded rows had ids of another"):
        again = study(None, out, resume=True, progress=lambda d, t: calls.append(d))
    assert calls[0] == 30 - 6  # every ok row done from the start; the failed ones again
    after = {r.index: r for r in load_rows(out)}
    assert {r.id for r in after.values()} == {t.id for t in spec.rows()}
    assert sorted(p.stem for p in (out / "rows").iterdir()) == sorted(r.id for r in again.rows)
    for i, r in before.items():
        assert after[i].id == r.id
        if r.ok:
            assert after[i].pid == r.pid and after[i].values == r.values  # not recomputed
    assert (out / "images" / f"{before[3].id}-bands.png").read_bytes() == b"png"
    assert not again.missing


def test_render_row_ids_stay_when_the_scene_format_gains_a_key_at_its_default(
    tmp_path, monkeypatch
):
    """A render row's id hashes its scene's keys off their defaults (``Scene.identity``),
    not ``Scene.to_dict``, which a later version writes with more keys."""
    text = SYNTHETIC.replace('kind = "synthetic"', 'kind = "render"').split("[synthetic]")[0]
    spec = _spec(tmp_path, text)
    ids = [t.id for t in spec.rows()]
    real = Scene.to_dict
    monkeypatch.setattr(Scene, "to_dict", lambda self: {**real(self), "later": {"key": 1.0}})
    study_spec._ROWS.clear()
    rows = spec.rows()
    assert rows[0].scene["later"] == {"key": 1.0}  # (the patched form is what rows carry)
    assert [t.id for t in rows] == ids


def test_resume_refuses_a_different_spec_and_fresh_run_refuses_a_used_folder(tmp_path):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    study(spec, out)
    with pytest.raises(MeshlightError, match="already holds a study"):
        study(spec, out)
    other = _spec(tmp_path, SYNTHETIC.replace("level = [0, 1, 2]", "level = [0]"), "o.toml")
    with pytest.raises(MeshlightError, match="different study"):
        study(other, out, resume=True)
    with pytest.raises(MeshlightError, match="no study.json"):
        study(None, tmp_path / "empty", resume=True)
    clear(out)
    assert not (out / "rows").exists() and not (out / "study.json").exists()
    study(other, out)  # the cleared folder takes a new study


def test_timeout_row_is_recorded_and_the_study_goes_on(tmp_path):
    # the limit covers a fresh worker's start-up on a loaded machine; the hung row passes it
    text = SYNTHETIC.replace("timeout = 20", "timeout = 2").replace(
        "fail_level = 1", "hang_level = 2"
    )
    spec = _spec(
        tmp_path,
        text.replace('normals = ["uniform", "max"]', 'normals = ["max"]').replace(
            'shading = ["flat", "gouraud", "phong"]', 'shading = ["flat"]'
        ),
    )
    result = study(spec, tmp_path / "out", jobs=2)
    [hung] = result.failures
    assert hung.params["level"] == 2 and hung.status == "timeout"
    assert "time limit" in hung.error
    assert sum(r.ok for r in result.rows) == 4


def test_recommendation_is_the_cheapest_row_meeting_every_threshold_fewer_faces_in_a_tie():
    def row(i, t, rms, sbc, sil, shading="gouraud"):
        return {
            "id": str(i),
            "status": "ok",
            "shading": shading,
            "base": "icosahedron",
            "level": i,
            "frequency": None,
            "stacks": None,
            "slices": None,
            "normals": "max",
            "reflection": "blinn-phong",
            "size": 256,
            "ppd": 60.0,
            "n_faces": 20 * 4**i,
            "time_total": t,
            METRICS["rms"]: rms,
            METRICS["sbc"]: sbc,
            METRICS["silhouette"]: sil,
        }

    thr = {"sbc": 0.005, "silhouette_px": 0.5, "rms": 1.0}
    rows = [
        row(0, 0.001, 0.5, 0.001, 0.4),
        row(1, 0.004, 0.9, 0.004, 0.3),  # meets; within 50 % of row 3's time, fewer faces
        row(2, 0.002, 0.8, 0.006, 0.1),  # SBC too high
        row(3, 0.003, 0.2, 0.001, 0.2),  # meets, the fastest after row 0
        row(4, 0.0005, 1.0, 0.001, 0.1),  # RMS not below 1/255
    ]
    assert [meets(r, thr) for r in rows] == [True, True, False, True, False]
    [rec] = recommend(rows, thr)
    assert rec.best["id"] == "0" and rec.runner_up["id"] == "1"
    assert rec.n_measured == 5 and rec.n_meeting == 3
    assert rec.n_meeting_each == {"sbc": 4, "silhouette_px": 5, "rms": 4}
    text = rec.describe()
    assert text.startswith("For reflection blinn-phong, size 256, ppd 60.0: use Gouraud shading, ")
    assert "icosahedron level 0, max normals (20 faces, 1.0 ms," in text
    assert text.count("Runner-up: ") == 1 and "icosahedron level 1, max normals (80" in text
    assert "(SBC alone: 4, silhouette alone: 5, RMS alone: 4)" in text and "0.5 %" in text
    assert "tie" not in text and "prefer" not in text  # one answer; the rule is said once
    rows[0][METRICS["sbc"]] = math.nan  # unmeasured never meets
    [rec] = recommend(rows, thr)
    assert rec.best["id"] == "1" and rec.runner_up["id"] == "3"  # 4 ms ties 3 ms: fewer faces
    rows[1]["time_total"] = 0.0046  # no longer within 50 % of 3 ms
    [rec] = recommend(rows, thr)
    assert rec.best["id"] == "3" and rec.runner_up["id"] == "1"


# ---- mesh variants: silhouette refinement and simplification as axes ----------------------
VARIANTS = SYNTHETIC.replace(
    'normals = ["uniform", "max"]',
    'normals = ["uniform", "max"]\nrefine_silhouette = ["none", 0.5]\nsimplify = ["none", 0.25]',
)


def test_variant_axes_set_or_drop_the_scene_tables_and_keep_plain_row_ids(tmp_path):
    plain = _spec(tmp_path).rows()
    spec = _spec(tmp_path, VARIANTS, "v.toml")
    rows = spec.rows()
    assert len(rows) == 5 * 2 * 2 * 2 * 3
    by = {(r.params["refine_silhouette"], r.params["simplify"]): [] for r in rows}
    for r in rows:
        by[(r.params["refine_silhouette"], r.params["simplify"])].append(r)
    assert set(by) == {(None, None), (0.5, None), (None, 0.25), (0.5, 0.25)}
    for (refine, simplify), group in by.items():
        for r in group:
            mesh = r.scene["mesh"]
            assert mesh.get("refine_silhouette") == (
                None if refine is None else {"max_error_px": refine}
            )
            assert mesh.get("simplify") == (None if simplify is None else {"ratio": simplify})
    # the plain rows are the rows of the study without the axes: old folders stay resumable
    assert [r.id for r in by[(None, None)]] == [r.id for r in plain]
    # a study.json written before the variant axes existed
    stored = _spec(tmp_path).to_dict()
    variant_axes = ("refine_silhouette", "simplify")
    old = {**stored, "axes": {k: v for k, v in stored["axes"].items() if k not in variant_axes}}
    old_spec = StudySpec.from_stored(old, "study.json without the variant axes")
    assert [r.id for r in old_spec.rows()] == [r.id for r in plain]
    assert old_spec.to_dict() == stored  # so --resume with the study file still matches


def test_a_scene_with_refinement_sweeps_its_own_bound_by_default(tmp_path):
    text = SYNTHETIC + "\n[scene.mesh]\nrefine_silhouette = { max_error_px = 0.25 }\n"
    rows = _spec(tmp_path, text, "r.toml").rows()
    assert {r.params["refine_silhouette"] for r in rows} == {0.25}
    assert rows[0].scene["mesh"]["refine_silhouette"] == {"max_error_px": 0.25}
    assert all(r.params["simplify"] is None and "simplify" not in r.scene["mesh"] for r in rows)


def _row(i, t, sil, faces, refine=None, level=1, shading="phong"):
    return {
        "id": str(i),
        "status": "ok",
        "shading": shading,
        "base": "icosahedron",
        "level": level,
        "frequency": None,
        "stacks": None,
        "slices": None,
        "normals": "max",
        "simplify": None,
        "refine_silhouette": refine,
        "reflection": "blinn-phong",
        "size": 256,
        "ppd": 60.0,
        "n_vertices": faces // 2 + 2,
        "n_faces": faces,
        "time_total": t,
        METRICS["rms"]: 0.5,
        METRICS["sbc"]: 0.001,
        METRICS["silhouette"]: sil,
    }


def test_recommendation_weighs_refined_silhouettes_and_skips_refinements_that_split_nothing():
    thr = {"sbc": 0.005, "silhouette_px": 0.5, "rms": 1.0}
    rows = [
        _row(0, 0.010, 1.1, 320, level=2),  # silhouette too coarse
        _row(1, 0.014, 0.2, 700, refine=0.5, level=2),  # refined: meets, cheaper than level 3
        _row(2, 0.020, 0.3, 1280, level=3),
        _row(3, 0.015, 0.3, 1280, refine=0.5, level=3),  # split nothing: the same mesh as 2
    ]
    [rec] = recommend(rows, thr)
    assert rec.best["id"] == "1" and rec.runner_up["id"] == "2"
    assert rec.n_measured == 3 and rec.n_meeting == 2
    assert "icosahedron level 2 with the silhouette refined to 0.5 px" in rec.describe()


def test_report_and_charts_survive_unmeasured_metrics(tmp_path):
    """Row files store NaN as null: findings and charts skip what was not measured."""
    from meshlight.analysis.charts import make_charts
    from meshlight.analysis.report import render_report

    text = (
        VARIANTS.replace("fail_level = 1", "")
        .replace('normals = ["uniform", "max"]', 'normals = ["max"]')
        .replace('shading = ["flat", "gouraud", "phong"]', 'shading = ["gouraud", "phong"]')
        .replace(
            'simplify = ["none", 0.25]',
            'simplify = ["none", 0.25]\nreflection = ["blinn-phong", "phong"]',
        )
    )
    spec = _spec(tmp_path, text + "\n[scene.material]\nspecular = [0.5, 0.5, 0.5]\n", "n.toml")
    flat = [run_task(t.to_dict()).flat() for t in spec.rows()]  # in process: fast
    for i, r in enumerate(flat):
        for key in list(METRICS.values())[i % 3 :: 3]:
            r[key] = None
    charts = make_charts(flat, tmp_path / "charts", tmp_path / "images")
    report = render_report(spec, flat, [], charts, recommend(flat, spec.thresholds), tmp_path)
    assert "### Refined silhouettes and simplified meshes" in report
    assert "with the silhouette refined to 0.5 px" in report
    assert "simplified to 25 % of its faces" in report


def test_report_measures_timing_noise_on_identical_renders():
    from meshlight.analysis.recommend import TIMING_TIE, noise_words, rule_words, timing_noise

    rows = []
    for i, ratio in enumerate((1.2, 1.5, 2.0)):
        for t in (0.01, 0.01 * ratio):  # same mesh, same metrics, two times
            rows.append({**_row(i, t, 0.3, 320 * (i + 1)), "normals": f"n{t}"})
    rows.append(_row(9, 0.5, 0.3, 99))  # alone: no pair
    assert timing_noise(rows) == (3, 1.5, 2.0)
    text = noise_words(rows)
    assert text.startswith(rule_words()) and f"within {100 * TIMING_TIE:g} % of each" in text
    assert "3 groups of rows rendered identical images" in text
    assert "a median 1.50 times and at most 2.00 times" in text
    assert timing_noise(rows[:4]) is None  # two groups are too few to say
    assert noise_words(rows[:4]) == rule_words()


REAL_ROWS = """
version = 1
name = "real"
repeats = 2
timeout = 60
[scene.image]
width = 48
height = 48
[axes]
base = ["icosahedron"]
level = [1]
normals = ["uniform", "max"]
refine_silhouette = ["none", 0.5]
shading = ["flat", "phong"]
reflection = ["blinn-phong", "phong"]
"""


def test_rows_share_preparations_and_comparisons_and_keep_their_values(tmp_path, monkeypatch):
    import meshlight.assembly
    from meshlight.analysis import measure, metrics

    tasks = [t.to_dict() for t in _spec(tmp_path, REAL_ROWS).rows()]
    measure._PREPARED.clear()
    measure._COMPARED.clear()
    compared = []
    compare = metrics.start_compare
    monkeypatch.setattr(
        metrics, "start_compare", lambda *a, **k: compared.append(1) or compare(*a, **k)
    )
    shared = {}
    for t in tasks:  # in the study's order: 4 rows (shading x reflection) per mesh
        record = run_task(t)
        assert record.ok, record.error
        shared[t["id"]] = record
    # flat shading does not read the normals weighting: its images repeat, compared once
    assert len(compared) < len(tasks)
    calls = []
    prepare = meshlight.assembly.prepare_mesh
    monkeypatch.setattr(
        meshlight.assembly, "prepare_mesh", lambda *a, **k: calls.append(1) or prepare(*a, **k)
    )
    for t in tasks:
        measure._PREPARED.clear()  # every row prepares its own mesh, as before the memos
        measure._COMPARED.clear()  # and compares its image afresh
        record = run_task(t)
        values = {k: v for k, v in record.values.items() if not k.startswith("time_")}
        assert values == {
            k: v for k, v in shared[t["id"]].values.items() if not k.startswith("time_")
        }
        images, before = record.images, shared[t["id"]].images
        assert images.keys() == before.keys()
        assert all(np.array_equal(images[k], before[k]) for k in images)
        assert all(record.values[f"time_{s}"] > 0 for s in ("build", "rasterize", "shade"))
    assert len(calls) == 2 * len(tasks)  # repeats = 2 preparations a row without the memo
    calls.clear()
    for t in tasks[:4]:  # one mesh's rows: prepared (twice, timed) for the first only
        run_task(t)
    assert len(calls) == 2


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("repeats", -1, "repeats: must lie in [1, inf), got -1"),  # (rows: UnboundLocalError)
        ("repeats", 1.5, "repeats: must be an integer"),
        ("timeout", float("nan"), "timeout: must be finite"),
        ("images", "no", "images: must be true or false"),
        ("thresholds", {"sbc": -1.0, "silhouette_px": 0.5, "rms": 1.0}, "thresholds.sbc"),
    ],
)
def test_a_study_json_edited_out_of_range_is_refused_as_its_file_would_be(key, value, words):
    spec = StudySpec.from_dict({"version": 1, "kind": "synthetic", "axes": {"level": [0]}})
    data = {**spec.to_dict(), key: value}
    with pytest.raises(MeshlightError) as err:
        StudySpec.from_stored(data, "out/study.json")
    assert str(err.value).startswith("out/study.json: ") and words in str(err.value)


def test_two_loop_surfaces_of_one_file_name_keep_their_own_charts():
    """loop:a/cube.obj and loop:b/cube.obj had one slug, 'loop-cube': the later surface's
    charts replaced the earlier's (files and report entries alike)."""
    from meshlight.analysis.charts import chart_prefixes

    surfaces = ["sphere", "loop:a/cube.obj", "loop:b/cube.obj", "torus:1:0.25"]
    assert chart_prefixes(surfaces) == ["", "loop-cube-", "loop-cube-3-", "torus-1-0.25-"]
    assert chart_prefixes(["loop:a/cube.obj", "loop:b/cube.obj"]) == ["", "loop-cube-2-"]
    # a suffixed slug that is another surface's own slug is passed over too
    got = chart_prefixes(["sphere", "loop:a/cube.obj", "loop:cube-3.obj", "loop:b/cube.obj"])
    assert got == ["", "loop-cube-", "loop-cube-3-", "loop-cube-4-"]
