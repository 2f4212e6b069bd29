"""``meshlight sample``: the list, each kind written where it is asked, and its refusals."""

from __future__ import annotations

import tomllib

import pytest

from meshlight.analysis.study_spec import StudySpec
from meshlight.data import samples
from meshlight.scene import Scene

SCENES = [s.qualified for s in samples() if s.kind == "scene"]


def test_no_name_lists_every_sample_once(cli):
    code, out, _ = cli("sample")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == [s.qualified for s in samples()]
    assert "scene/default" in names and "study/default" in names and "mesh/bunny" in names


@pytest.mark.parametrize("name", SCENES)
def test_a_scene_without_o_is_its_toml_on_stdout_and_with_o_the_same_file(cli, tmp_path, name):
    code, out, err = cli("sample", name)
    assert code == 0 and err == ""
    assert isinstance(Scene.from_dict(tomllib.loads(out)), Scene)
    target = tmp_path / "s.toml"
    code, written, _ = cli("sample", name, "-o", target)
    assert code == 0 and written.strip() == str(target.resolve())
    assert target.read_text() == out
    assert Scene.from_toml(target) == Scene.from_dict(tomllib.loads(out))


def test_a_study_is_written_with_its_scene_beside_it_and_works_from_another_folder(
    cli, tmp_path, monkeypatch
):
    target = tmp_path / "mine" / "s.toml"
    target.parent.mkdir()
    code, out, _ = cli("sample", "study/default", "-o", target)
    assert code == 0
    scene = target.with_name("s.scene.toml")
    assert out.split() == [str(target.resolve()), str(scene.resolve())]
    assert tomllib.loads(target.read_text())["scene_file"] == "s.scene.toml"
    monkeypatch.chdir(tmp_path)
    spec = StudySpec.from_toml(target.relative_to(tmp_path))
    assert spec.rows()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["sample", "study/default"], "a study is written to a file: give -o FILE (the study"),
        (["sample", "mesh/bunny"], "a mesh is written to a file: give -o FILE"),
        (["sample", "scene/default", "-o", "{tmp}/x.txt"], "name it *.toml, not"),
        (["sample", "-o", "{tmp}/x.toml"], "-o needs a NAME"),
        (["sample", "scene/defualt"], "did you mean 'scene/default'?"),
    ],
)
def test_refusals_are_one_error_line_and_write_nothing(cli, tmp_path, argv, words):
    """Each is a usage error (exit 2, as the README says of an unknown value or a missing
    flag; they were 1)."""
    code, out, err = cli(*[a.format(tmp=tmp_path) for a in argv])
    assert code == 2, err
    assert out == ""
    assert err.count("\n") == 1 and words in err
    assert list(tmp_path.iterdir()) == []
