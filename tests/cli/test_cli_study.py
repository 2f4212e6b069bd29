"""``meshlight study`` and ``meshlight demo``: flags, errors, interruption and --resume."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from meshlight.analysis.rows import comparable
from meshlight.analysis.runner import load_rows
from meshlight.analysis.study import study
from meshlight.analysis.study_spec import StudySpec
from meshlight_cli.main import main

SYNTHETIC = """
version = 1
name = "cli"
kind = "synthetic"
repeats = 1
timeout = 60
[axes]
base = ["icosahedron", "octahedron"]
level = [0, 1, 2, 3]
shading = ["flat", "phong"]
[synthetic]
sleep = {sleep}
"""


def _write(tmp_path, sleep=0.0):
    path = tmp_path / "study.toml"
    path.write_text(SYNTHETIC.format(sleep=sleep))
    return path


def test_flags_override_the_study_file_and_recommend_prints(tmp_path, capsys):
    spec = _write(tmp_path)
    out = tmp_path / "out"
    code = main(
        [
            "study",
            str(spec),
            "--out",
            str(out),
            "--level",
            "0,2",
            "--shading",
            "flat",
            "--jobs",
            "2",
            "--recommend",
            "--sbc",
            "100",
            "--rms",
            "1000",
            "--silhouette-px",
            "1000",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert f"report: {out / 'report.md'}" in text and f"page:   {out / 'report.html'}" in text
    assert ": use Flat shading, " in text and "configurations meet SBC < 100 %" in text
    assert text.count("times within 50 % of each other are a tie") == 1  # said once
    rows = load_rows(out)
    assert sorted((r.params["base"], r.params["level"]) for r in rows) == [
        ("icosahedron", 0),
        ("icosahedron", 2),
        ("octahedron", 0),
        ("octahedron", 2),
    ]
    stored = json.loads((out / "study.json").read_text())
    assert stored["axes"]["shading"] == ["flat"]


def test_resume_recommends_again_with_new_thresholds(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["study", str(_write(tmp_path)), "--out", str(out), "--level", "0,1"]) == 0
    rows = (out / "results.csv").read_text()
    capsys.readouterr()
    argv = ["study", "--resume", str(out), "--recommend", "--sbc", "100", "--rms", "1000"]
    argv += ["--silhouette-px", "1000"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "configurations meet SBC < 100 %" in text
    assert "RMS error < 1000/255" in text
    assert (out / "results.csv").read_text() == rows  # the thresholds are not in the rows


def test_a_study_from_flags_alone_renders_real_rows(tmp_path, capsys):
    scene = Path(__file__).resolve().parents[2] / "data" / "scenes" / "default.toml"
    out = tmp_path / "flags"
    argv = [
        "study",
        "--scene",
        str(scene),
        "--base",
        "octahedron,uv",
        "--level",
        "0,1",
        "--uv",
        "4x8",
        "--shading",
        "gouraud",
        "--size",
        "48",
        "--repeats",
        "1",
        "--no-images",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    rows = {(r.params["base"], r.params["level"]): r for r in load_rows(out)}
    assert set(rows) == {("octahedron", 0), ("octahedron", 1), ("uv", None)}
    assert all(r.ok for r in rows.values()), [r.error for r in rows.values()]
    octa = rows[("octahedron", 1)].values
    assert (octa["n_vertices"], octa["n_edges"], octa["n_faces"]) == (18, 48, 32)
    assert octa["q_euler_characteristic"] == 2 and octa["q_watertight"] is True
    for stage in ("build", "normals", "rasterize", "shade"):
        assert octa[f"time_{stage}"] > 0
    assert octa["width"] == 48 and octa["shading_rms"] > 0
    assert not (out / "images").exists()


def test_a_study_from_flags_alone_sweeps_the_default_scene_of_shade():
    """No study file, no --scene: the rows are the default scene (``meshlight shade``'s), so
    the row of the default scene's own configuration is that scene, key for key."""
    from meshlight.data import DEFAULT_SCENE
    from meshlight.scene import Scene
    from meshlight_cli.main import build_parser
    from meshlight_cli.study import build_spec

    flags = ["--base", "icosahedron", "--level", "3", "--normals", "uniform", "--shading",
             "gouraud", "--reflection", "blinn-phong", "--size", "512", "--refine-silhouette",
             "none", "--simplify", "none", "--out", "x"]  # fmt: skip
    spec = build_spec(build_parser().parse_args(["study", *flags]))
    [row] = spec.rows()
    assert row.scene == Scene.from_toml(DEFAULT_SCENE).to_dict()
    assert spec.base_dir == str(DEFAULT_SCENE.parent)
    [row] = build_spec(build_parser().parse_args(["study", *flags, "--size", "64"])).rows()
    assert row.scene["lights"] == Scene.from_toml(DEFAULT_SCENE).to_dict()["lights"]
    assert row.scene["image"]["width"] == 64


@pytest.mark.parametrize(
    "argv, words, status",
    [
        (["study", "--out", "A", "--resume", "B"], "exactly one of --out DIR", 2),
        (["study", "{spec}", "--out", "{tmp}/o", "--shading", "toon"], "did you mean 'phong'", 2),
        (["study", "--out", "{tmp}/o", "--base", "icosa,uv"], "did you mean 'icosahedron'", 2),
        (["study", "{spec}", "--out", "{tmp}/o", "--uv", "16by32"], "--uv '16by32'", 2),
        (["study", "--resume", "{tmp}", "--level", "1"], "--resume takes the study", 2),
        (["study", "--resume", "{tmp}", "--sbc", "1"], "no study.json", 1),
        # a scene of objects (or a study file) as a mesh study's --scene: "the command
        # line: objects: give [mesh] (one object) or [[objects]], not both"
        (
            ["study", "--mesh", "{spec}", "--scene", "{objects}", "--out", "{tmp}/o"],
            "--scene {objects}: has [[objects]]; a mesh study",
            2,
        ),
        (
            ["study", "--mesh", "{spec}", "--scene", "{spec}", "--out", "{tmp}/o"],
            "{spec}: name: unknown key",
            1,
        ),
        # with --resume the threshold flags went unchecked: "none ... meets SBC < nan %"
        # (usage errors naming the flag, in its unit: they said 'thresholds.sbc: must lie in
        # (0, inf), got -0.01' for --sbc -1, and exited 1)
        (["study", "--resume", "{tmp}", "--sbc", "nan"], "--sbc: give a finite number", 2),
        (["study", "--resume", "{tmp}", "--rms", "-1"], "--rms: give a finite number above 0", 2),
        (["study", "{spec}", "--out", "{tmp}/o", "--sbc", "-1"], "(in %), got -1", 2),
        (["study", "--mesh", "{spec}", "--out", "{tmp}/o", "--rms", "inf"], "--rms: give", 2),
        (["study", "--out", "{tmp}/o", "--silhouette-px", "0"], "--silhouette-px: give", 2),
        (["study", "--resume", "{tmp}"], "no study.json", 1),
        (
            ["study", "{tmp}/missing.toml", "--out", "{tmp}/o"],
            "missing.toml: no such study file",
            1,
        ),
        # an empty list was silently the default ("" is falsy), not an error
        (["study", "--out", "{tmp}/o", "--level", ""], "--level: give at least one value", 2),
        (["study", "--out", "{tmp}/o", "--shading", " "], "--shading: give at least one", 2),
        (["study", "--mesh", "{spec}", "--out", "{tmp}/o", "--simplify", ""], "give at least", 2),
        # a mesh study's list flags named the spec's fields and exited 1: 'the command
        # line: ratios repeat a value: [0.5, 0.5]', 'ratio: must lie in (0, 1], got 1.5'
        *[
            (["study", "--mesh", "{spec}", "--out", "{tmp}/o", f"--{flag}", value], words, 2)
            for flag, value, words in [
                ("simplify", "0.5,0.5", "--simplify '0.5,0.5': '0.5' repeats a value; give"),
                ("simplify", "0.2,0.20", "'0.20' repeats a value"),
                ("simplify", "1.5", "--simplify: must lie in (0, 1], got 1.5"),
                ("refine-silhouette", "none,none", "--refine-silhouette 'none,none': 'none' rep"),
                ("refine-silhouette", "-1", "--refine-silhouette: must lie in (0, inf), got -1"),
                ("methods", "fast,fast", "--methods 'fast,fast': 'fast' repeats a value"),
                ("methods", "fast,qem", "--methods: 'qem' is not one of fast, meshlab, igl"),
                ("size", "0", "--size: must lie in [1, 16384], got 0"),
            ]
        ],
        # (and the tessellation study's axis flags: 'the command line: axes.level: ...')
        (["study", "--out", "{tmp}/o", "--level", "1,1"], "--level '1,1': '1' repeats", 2),
        (["study", "--out", "{tmp}/o", "--uv", "8x16,8X16"], "'8X16' repeats a value", 2),
        # a flag's value outside its key's range (or what the others take) is the flag's usage
        # error, as shade's are (shade --sphere icosahedron:40 exited 2, study --level 40 1)
        *[
            (["study", "{spec}", "--out", "{tmp}/o", f"--{flag}", value], words, 2)
            for flag, value, words in [
                ("level", "40", "--level: must lie in [0, 12], got 40"),
                ("size", "100000", "--size: must lie in [1, 16384], got 100000"),
                ("ppd", "0", "--ppd: must lie in [0.001, 10000], got 0"),
                ("simplify", "2", "--simplify: must lie in (0, 1], got 2"),
                ("surface", "torus:1:2", "--surface: minor 2 >= major 1 makes a self-int"),
                ("base", "lattice", "--base: 'lattice' tessellates none of the surfaces"),
                ("repeats", "0", "--repeats: give a number of renders of 1 or more, got 0"),
                ("timeout", "-1", "--timeout: give a finite number of seconds above 0, got -1"),
                ("jobs", "0", "--jobs: give a positive number of worker processes, got 0"),
            ]
        ],
        (["study", "--mesh", "{spec}", "--out", "{tmp}/o", "--repeats", "0"], "--repeats: g", 2),
        (["study", "--shadows", "--out", "{tmp}/o", "--timeout", "0"], "--timeout: give", 2),
        # (the study file's own values are its errors, at run time)
        (["study", "{level40}", "--out", "{tmp}/o"], "level40.toml: axes.level: must lie in", 1),
        (["study", "--surface", "loop:{tmp}/no.ply", "--out", "{tmp}/o"], "no such mesh file", 1),
    ],
)
def test_user_errors_are_one_line_with_status_2_for_usage_1_at_run_time(
    tmp_path, capsys, argv, words, status
):
    spec = _write(tmp_path)
    objects = tmp_path / "objects.toml"
    objects.write_text("[[objects]]\nmesh = { sphere = {} }\n")
    level40 = tmp_path / "level40.toml"
    level40.write_text(spec.read_text().replace("level = [0, 1, 2, 3]", "level = [40]"))
    argv = [a.format(spec=spec, tmp=tmp_path, objects=objects, level40=level40) for a in argv]
    words = words.format(spec=spec, objects=objects)
    assert main(argv) == status
    err = capsys.readouterr().err
    assert err.startswith("error: ") and words in err and "Traceback" not in err


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its reaper counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_driver_killed_then_resume_equals_an_uninterrupted_run(tmp_path, sig):
    spec_path = _write(tmp_path, sleep=0.25)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "meshlight",
            "study",
            str(spec_path),
            "--out",
            str(out),
            "--jobs",
            "2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while len(list((out / "rows").glob("[!.]*.json"))) < 4:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    if sig == signal.SIGTERM:
        assert proc.returncode == 130 and "meshlight study --resume" in err
    else:
        assert proc.returncode == -signal.SIGKILL
    before = {r.id: r for r in load_rows(out)}
    assert 4 <= len(before) < 16
    # the killed driver's workers do not outlive it
    workers = {r.pid for r in before.values()}
    t_end = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < t_end:
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers)

    assert main(["study", "--resume", str(out), "--jobs", "2"]) == 0
    after = {r.id: r for r in load_rows(out)}
    assert len(after) == 16
    for i, r in before.items():  # finished rows were not recomputed
        assert after[i] == r
    fresh = study(StudySpec.from_toml(spec_path), tmp_path / "ref", jobs=2)
    resumed = json.loads((out / "results.json").read_text())["rows"]
    assert comparable(resumed) == comparable([r.flat() for r in fresh.rows])


def test_ctrl_c_while_the_charts_are_drawn_exits_130_and_leaves_no_half_written_file(tmp_path):
    from PIL import Image

    spec_path = _write(tmp_path)
    for attempt in range(3):  # the signal must land between the first chart and the report
        out = tmp_path / f"out{attempt}"
        argv = [sys.executable, "-m", "meshlight", "study", str(spec_path), "--out", str(out)]
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first_chart = out / "charts" / "convergence.png"
        while not first_chart.exists() and proc.poll() is None:
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)  # a real Ctrl-C: the next chart is being drawn
        _, err = proc.communicate(timeout=60)
        if proc.returncode != 0:
            break
    assert proc.returncode == 130, err
    assert "interrupted: finished rows are kept in" in err and "Traceback" not in err
    files = [p for p in out.rglob("*") if p.is_file()]
    assert not [p for p in files if p.name.startswith(".")]  # no temporary file left
    for png in out.glob("charts/*.png"):  # every chart there is whole
        with Image.open(png) as im:
            im.verify()
    assert not (out / "report.md").exists()  # the report comes after the charts
    assert main(["study", "--resume", str(out)]) == 0
    assert (out / "report.md").exists() and len(list(out.glob("charts/*.png"))) == 4


def test_demo_runs_a_study_file_into_one_folder_and_replaces_a_previous_demo(tmp_path, capsys):
    spec = _write(tmp_path)
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--study", str(spec), "--jobs", "2"]) == 0
    first = capsys.readouterr().out
    assert f"open {out / 'report.md'}" in first and "For reflection" in first
    assert (out / "report.md").exists() and (out / "results.csv").exists()
    assert f"shadowed scene (ray traced): {out / 'shadows.png'}" in first
    shadows = np.asarray(PILImage.open(out / "shadows.png"), dtype=float)
    assert shadows.shape == (192, 256, 3) and shadows.std() > 10  # a picture, not a blank
    assert main(["demo", "--out", str(out), "--study", str(spec), "--jobs", "1"]) == 0
    assert len(load_rows(out)) == 16


def test_demo_runs_its_studies_side_by_side_and_sums_them_up_in_one_json(tmp_path, capsys):
    first = _write(tmp_path)
    second = tmp_path / "second.toml"
    second.write_text(first.read_text().replace('name = "cli"', 'name = "second"'))
    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--study", str(first), "--study", str(second)]
    assert main([*argv, "--jobs", "1", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)  # one object: the first study's
    assert summary["report"] == str(out / "report.md")
    assert summary["beside"]["second"]["report"] == str(out / "second" / "report.md")
    assert len(load_rows(out)) == len(load_rows(out / "second")) == 16
    from meshlight_cli.demo import DEMO_STUDIES, default_study_path

    assert [StudySpec.from_toml(default_study_path(n)).name for n in DEMO_STUDIES] == [
        "default", "torus"
    ]  # fmt: skip


def test_refined_silhouettes_and_simplified_meshes_are_swept_end_to_end(tmp_path, capsys):
    scene = Path(__file__).resolve().parents[2] / "data" / "scenes" / "default.toml"
    out = tmp_path / "variants"
    argv = ["study", "--scene", str(scene), "--base", "icosahedron", "--level", "1"]
    argv += ["--shading", "phong", "--normals", "max", "--size", "96", "--repeats", "1"]
    argv += ["--refine-silhouette", "none,0.5", "--simplify", "none,0.5", "--no-images"]
    argv += ["--out", str(out), "--recommend", "--sbc", "100", "--rms", "100"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    rows = {(r.params["refine_silhouette"], r.params["simplify"]): r for r in load_rows(out)}
    assert all(r.ok for r in rows.values()), [r.error for r in rows.values()]
    plain, refined = rows[(None, None)].values, rows[(0.5, None)].values
    simplified = rows[(None, 0.5)].values
    sil = "silhouette_mean_px"
    # the refinement splits edges along the outline only, until it is within the bound
    assert plain["n_faces"] == 80 < refined["n_faces"]
    assert refined[sil] < 0.5 < plain[sil]
    assert simplified["n_faces"] <= 48  # about half of the 80
    # the refined level 1 is the only configuration meeting the 0.5 px silhouette threshold
    assert "icosahedron level 1 with the silhouette refined to 0.5 px" in printed
    report = (out / "report.md").read_text()
    assert "Refining rounds the outline" in report
    assert f"80 -> {refined['n_faces']} faces, silhouette {plain[sil]:.2f} -> " in report
    assert "simplified to 50 % of its faces" in report


def test_recommend_says_so_when_no_row_succeeded(tmp_path, capsys):
    """Every row failed (here: past its time limit): --recommend printed the rule and no
    answer at all."""
    argv = ["study", "--level", "0", "--size", "16", "--repeats", "1", "--no-images",
            "--timeout", "1e-9", "--out", str(tmp_path / "s"), "--recommend"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "rows: 0 ok, 1 failed" in out
    assert "No successful rows to recommend from." in out


def test_a_file_in_place_of_a_study_subfolder_is_named_in_one_line(tmp_path, capsys):
    """rows/, images/ or charts/ taken by a file: the runner's and the charts' own mkdir
    gave main's fallback 'x/charts: cannot use it (File exists)'."""
    out = tmp_path / "s"
    argv = ["study", "--level", "0", "--size", "16", "--repeats", "1", "--shading", "flat"]
    assert main([*argv, "--out", str(out)]) == 0
    for sub in ("charts", "rows"):
        shutil.rmtree(out / sub)
        (out / sub).write_text("")
        capsys.readouterr()
        assert main(["study", "--resume", str(out)]) == 1
        err = capsys.readouterr().err
        words = "a file of that name is in the way; give a folder for the output"
        assert [x for x in err.splitlines() if not x.startswith("study: ")] == [
            f"error: {out / sub}: {words}"
        ]
        (out / sub).unlink()


@pytest.mark.parametrize(
    ("names", "words"),
    [
        # two studies beside the first, both unnamed ("default"): the third cleared the
        # second's folder and took it; the JSON's "beside" kept one of the two
        (("a", "default", "default"), "'default' is also"),
        (("a", "../escape"), "'../escape' is not a plain folder name"),
        (("a", "rows"), "'rows' is one of the first study's own"),
        (("a", "report.md"), "'report.md' is one of the first study's own"),
        (("a", "shadows.png"), "'shadows.png' is one of the first study's own"),
    ],
)
def test_demo_refuses_studies_beside_the_first_that_would_share_a_folder(
    tmp_path, capsys, names, words
):
    base = _write(tmp_path).read_text()
    paths = []
    for i, name in enumerate(names):
        paths.append(tmp_path / f"s{i}.toml")
        paths[-1].write_text(base.replace('name = "cli"', f'name = "{name}"'))
    argv = ["demo", "--out", str(tmp_path / "demo"), *(f"--study={p}" for p in paths)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {paths[-1]}: name ") and words in err, err
    assert not (tmp_path / "demo").exists()  # refused before any row ran


def test_a_used_or_empty_folder_names_the_command_of_its_own_study(tmp_path, capsys):
    """The runner's words were the tessellation study's: 'continue it with --resume s' for a
    simplification study (that is 'meshlight simplify --study s --resume') or a shadow
    study, and 'start the study with --out' for simplify, which has no --out."""
    used = tmp_path / "used"
    used.mkdir()
    (used / "study.json").write_text("{}")
    cases = [
        (["simplify", "--study", str(used), "--quick"],
         f"continue it with meshlight simplify --study {used} --resume,"),
        (["study", "--shadows", "--out", str(used)],
         f"continue it with meshlight study --shadows --resume {used},"),
        (["study", "--level", "0", "--out", str(used)],
         f"continue it with meshlight study --resume {used},"),
        (["simplify", "--study", str(tmp_path / "none"), "--resume"],
         f"start one with meshlight simplify --study {tmp_path / 'none'}"),
        (["study", "--shadows", "--resume", str(tmp_path / "none")],
         f"start one with meshlight study --shadows --out {tmp_path / 'none'}"),
    ]  # fmt: skip
    for argv, words in cases:
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert err.startswith("error: ") and words in err, err
    assert not (tmp_path / "none").exists()


@pytest.mark.parametrize("value", ["1", "-1", "nan"])
def test_the_shadow_study_refuses_threshold_flags_whatever_their_value(tmp_path, capsys, value):
    """The flags were checked before --shadows refused them: --sbc -1 said 'thresholds.sbc:
    must lie in (0, inf)' (exit 1) where --sbc 1 said --shadows takes no threshold (2)."""
    assert main(["study", "--shadows", "--out", str(tmp_path / "s"), "--sbc", value]) == 2
    assert "threshold" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
