"""The study axes table drives the study file, the rows' scenes and the CLI's flags."""

from __future__ import annotations

import argparse

import pytest

from meshlight.analysis import rows as row_schema
from meshlight.analysis.axes import (
    AXES,
    CONDITION,
    MISSING,
    NONE,
    SURFACE,
    VARIANT,
    Choice,
    Numbers,
    Optional,
    Pairs,
    Surfaces,
    get_dotted,
)
from meshlight.analysis.study_spec import StudySpec
from meshlight.data import DEFAULT_SCENE
from meshlight.errors import MeshlightError
from meshlight_cli import study as cli


def _two_values(axis) -> tuple[str, list]:
    """Flag text for two valid values of the axis, and the values a study file gives."""
    v = axis.values
    if isinstance(v, Surfaces):
        return "sphere,ellipsoid:2:1:0.5", ["sphere", "ellipsoid:2:1:0.5"]
    if isinstance(v, Choice):
        return ",".join(v.choices[:2]), list(v.choices[:2])
    if isinstance(v, Pairs):
        return "4x8,6x12", [[4, 8], [6, 12]]
    if isinstance(v, Optional):
        return "none,0.5", [NONE, 0.5]
    if isinstance(v, Numbers) and v.integer:
        return "1,2", [1, 2]
    return "0.5,2", [0.5, 2.0]


def _flags_spec(**given) -> StudySpec:
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    argv = ["--out", "x"] + [a for k, v in given.items() for a in (f"--{k}", v)]
    return cli.build_spec(parser.parse_args(argv))


def _base_for(axis) -> dict[str, str]:
    """A fineness axis is swept on a base it refines."""
    return {"base": axis.bases[0]} if axis.bases else {}


@pytest.mark.parametrize("axis", AXES, ids=lambda a: a.name)
def test_every_axis_has_a_flag_that_reads_as_the_study_file_does(axis):
    text, values = _two_values(axis)
    base = _base_for(axis)
    from_flags = _flags_spec(**{axis.flag: text}, **base)
    table = {axis.name: values, **{k: [v] for k, v in base.items()}}
    # flags alone sweep the default scene (meshlight shade's): a study file naming it
    study = {"scene_file": str(DEFAULT_SCENE), "axes": table}
    from_file = StudySpec.from_dict(study, source="the command line")
    assert from_flags.axes[axis.name] == from_file.axes[axis.name] == values
    assert from_flags.to_dict() == from_file.to_dict()


@pytest.mark.parametrize("axis", [a for a in AXES if a.scene], ids=lambda a: a.name)
def test_each_row_scene_holds_its_axis_values_at_the_axis_scene_keys(axis):
    _, values = _two_values(axis)
    table = {axis.name: values, **{k: [v] for k, v in _base_for(axis).items()}}
    rows = StudySpec.from_dict({"axes": table, "kind": "synthetic"}).rows()
    assert len(rows) == 2
    for row in rows:
        got = [get_dotted(row.scene, k) for k in axis.scene]
        params = [row.params[c] for c in axis.columns]
        if axis.role == VARIANT and params == [None]:  # "none": the mesh step is left out
            assert get_dotted(row.scene, axis.scene[0].rpartition(".")[0]) is MISSING
        elif len(axis.columns) > 1:  # one value per key (UV stacks, slices)
            assert got == params
        else:  # one value for every key (size: width and height)
            assert got == params * len(axis.scene)


def test_the_row_schema_and_the_recommendation_keys_come_from_the_table():
    assert row_schema.PARAM_KEYS == tuple(c for a in AXES for c in a.columns)
    assert set(row_schema.FINENESS_KEYS) == {"level", "frequency", "stacks", "slices"}
    assert set(row_schema.VARIANT_KEYS) == {"simplify", "refine_silhouette"}
    assert set(row_schema.NAMED_CONDITION_KEYS) == {
        c for a in AXES if a.role in (SURFACE, CONDITION) for c in a.columns
    }
    assert "base" in row_schema.SERIES_KEYS and "level" not in row_schema.SERIES_KEYS
    assert not set(row_schema.CONFIG_KEYS) & set(row_schema.NAMED_CONDITION_KEYS)


@pytest.mark.parametrize(
    "flag, text, words",
    [
        ("level", "1,x", "--level '1,x': expected a comma-separated list"),
        ("uv", "16by32", "--uv '16by32': write stacks x slices"),
        ("simplify", ",", "--simplify: give at least one value"),
    ],
)
def test_bad_flag_text_names_the_flag(flag, text, words):
    with pytest.raises(MeshlightError, match=words.replace("(", r"\(")):
        _flags_spec(**{flag: text})


def test_level_and_frequency_exclude_each_other_and_the_scene_decides_the_default():
    with pytest.raises(MeshlightError, match="axes.level: give it or axes.frequency, not both"):
        StudySpec.from_dict({"axes": {"level": [1], "frequency": [2]}})
    by_frequency = StudySpec.from_dict({"scene": {"mesh": {"sphere": {"frequency": 3}}}})
    assert (by_frequency.axes["level"], by_frequency.axes["frequency"]) == ([], [3])
    # a UV base scene still gives a polyhedron swept beside it the scene's default level
    uv = StudySpec.from_dict(
        {"scene": {"mesh": {"sphere": {"base": "uv", "stacks": 6, "slices": 12}}},
         "axes": {"base": ["uv", "octahedron"]}}
    )  # fmt: skip
    assert [r.params for r in uv.rows()][0]["stacks"] == 6
    assert [(r.params["base"], r.params["level"]) for r in uv.rows()] == [
        ("uv", None),
        ("octahedron", 3),
    ]


def test_a_rectangular_scene_needs_an_explicit_size():
    scene = {"image": {"width": 300, "height": 200}}
    with pytest.raises(MeshlightError, match="axes.size: sets image.width and image.height"):
        StudySpec.from_dict({"scene": scene})
    spec = StudySpec.from_dict({"scene": scene, "axes": {"size": [64]}})
    assert spec.rows()[0].scene["image"]["width"] == spec.rows()[0].scene["image"]["height"]


def test_a_free_axis_can_name_a_key_of_one_entry_of_an_array_of_tables():
    scene = {"lights": [{"position": [0.0, 0.0, 1.0, 0.0]}, {"position": [1.0, 0.0, 0.0, 0.0]}]}
    spec = StudySpec.from_dict(
        {"scene": scene, "axes": {"lights.1.diffuse": [[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]]}}
    )
    rows = spec.rows()  # render rows: each resolved through the scene parser
    assert [r.scene["lights"][1]["diffuse"][:3] for r in rows] == [[0.2] * 3, [0.8] * 3]
    assert [r.scene["lights"][0]["diffuse"][:3] for r in rows] == [[1.0] * 3] * 2
    assert rows[0].params["axis:lights.1.diffuse"] == [0.2, 0.2, 0.2]
    words = r"axes.lights.2.diffuse: no such entry \(there are 2\)"
    with pytest.raises(MeshlightError, match=words):
        StudySpec.from_dict({"scene": scene, "axes": {"lights.2.diffuse": [[1, 1, 1]]}})


def test_a_free_axis_names_a_key_of_one_object():
    # [[objects]] keys are dotted scene keys (objects.0.mesh.sphere.level = objects[0]...),
    # their values checked by the scene's checker at that key
    from meshlight.analysis.axes import read_axes

    scene = {"objects": [{"mesh": {"sphere": {"level": 2}}}, {"mesh": {"plane": {}}}]}
    key = "objects.0.mesh.sphere.level"
    assert read_axes({key: [1, 3]}, scene, "s.toml")[key] == [1, 3]
    with pytest.raises(MeshlightError, match=r"^s.toml: axes.objects.0.mesh.sphere.level: must"):
        read_axes({key: [13]}, scene, "s.toml")
    with pytest.raises(MeshlightError, match=r"axes.objects.3.mesh.sphere.level: no such entry"):
        read_axes({"objects.3.mesh.sphere.level": [1]}, scene, "s.toml")
    # a source of one object replaces its other source (the [mesh] table's exclusive group)
    boxed = read_axes({"objects.1.mesh.box": [{"size": [1, 2, 1]}]}, scene, "s.toml")
    assert boxed["objects.1.mesh.box"] == [{"size": [1, 2, 1]}]


def test_a_free_axis_may_index_an_array_the_base_scene_leaves_to_its_default():
    """No [[lights]] in the base scene: OpenGL's light 0. The axis was checked against it,
    and then every row failed: 'lights[0].diffuse: no such entry (there are 0)'."""
    spec = StudySpec.from_dict({"axes": {"lights.0.diffuse": [[1, 0, 0], [0, 1, 0]]}})
    rows = spec.rows()
    assert [r.scene["lights"][0]["diffuse"][:3] for r in rows] == [[1, 0, 0], [0, 1, 0]]
    assert rows[0].scene["lights"][0]["space"] == "eye"  # the rest of light 0 as it was


@pytest.mark.parametrize(
    ("key", "values", "axis"),
    [  # a free axis that set a named axis's key overrode it: the rows said level 3 and
        # held 80 and 320 faces; or said gouraud and were drawn flat
        ("mesh.sphere.level", [1, 2], "level"),
        ("render.shading", ["flat"], "shading"),
        ("image.height", [16], "size"),
        ("mesh.sphere", [{"level": 1}], "surface"),
        ("mesh.surface", [{"kind": "torus"}], "surface"),
    ],
)
def test_a_free_axis_cannot_set_a_named_axis_key(key, values, axis):
    with pytest.raises(MeshlightError) as err:
        StudySpec.from_dict({"axes": {key: values}}, source="s.toml")
    assert str(err.value).startswith(f"s.toml: axes.{key}: sets ")
    assert f"the {axis} axis's; sweep axes.{axis}" in str(err.value)


def test_a_free_axis_beside_the_named_ones_is_still_free():
    spec = StudySpec.from_dict({"axes": {"mesh.sphere.radius": [1.0, 2.0], "level": [1]}})
    assert [r.scene["mesh"]["sphere"]["radius"] for r in spec.rows()] == [1.0, 2.0]
