"""Scene files: reading TOML (errors name the file), plain data and TOML output round trips,
the shipped example scenes."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import pytest

from meshlight.errors import MeshlightError
from meshlight.scene import RenderSpec, Scene, SimplifySpec, SphereSpec

SCENES = Path(__file__).resolve().parents[2] / "data" / "scenes"


def test_from_toml_names_the_file_in_errors(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[[lights]]\n[[lights]]\nposition = [0.0, 0.0, 1.0, 1.0]\nspot_cutoff = 91\n")
    with pytest.raises(MeshlightError, match=r"bad\.toml: lights\[1\]\.spot_cutoff: must lie"):
        Scene.from_toml(p)
    p.write_text("[image\nwidth = 3\n")
    with pytest.raises(MeshlightError, match=r"bad\.toml: not valid TOML"):
        Scene.from_toml(p)
    # (files.read_text's words, as for every file meshlight reads)
    with pytest.raises(MeshlightError, match=r"missing\.toml: no such scene file$"):
        Scene.from_toml(tmp_path / "missing.toml")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(MeshlightError, match=r"folder\.toml: is a folder, not a scene file$"):
        Scene.from_toml(tmp_path / "folder.toml")


def test_a_scene_file_with_a_byte_order_mark_reads_as_without(tmp_path):
    """Windows editors save UTF-8 with a BOM: it was 'not valid TOML: Invalid statement (at
    line 1, column 1)'."""
    text = "[image]\r\nwidth = 8\r\nheight = 6\r\n"
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    (tmp_path / "plain.toml").write_bytes(text.encode())
    bom, plain = (Scene.from_toml(tmp_path / f"{n}.toml") for n in ("bom", "plain"))
    assert bom == plain and (bom.image.width, bom.image.height) == (8, 6)


RICH = {
    "mesh": {
        "path": "/data/model.ply",
        "normals": "angle",
        "crease_angle": 60,
        "simplify": {"ratio": 0.25, "method": "igl", "preserve_border": True},
        "refine_silhouette": {"max_error_px": 0.25},
    },
    "camera": {"eye": [1, 2, 3], "up": [0, 0, 1], "fovy": 45},
    "image": {"width": 320, "height": 200, "samples": 4, "background": [0.1, 0.2, 0.3]},
    "render": {"shading": "phong", "reflection": "phong", "interpolation": "screen"},
    "light_model": {"local_viewer": True, "two_side": True},
    "lights": [
        {"space": "eye", "position": [1, 1, 1, 0]},
        {"position": [0, 2, 2, 1], "spot_cutoff": 20, "spot_exponent": 5.5, "diffuse": [1, 0, 0]},
    ],
    "material": {"specular": [1, 1, 1], "shininess": 0.1 + 0.2, "emission": [0, 0, 0.05]},
    "fog": {"mode": "exp2", "density": 0.3, "color": [0.5, 0.5, 0.5]},
}


SOME_SCENES = pytest.mark.parametrize(
    "scene",
    [
        Scene(),
        Scene.from_dict(RICH),
        Scene.from_dict({"lights": [], "mesh": {"sphere": {"base": "uv", "slices": 7}}}),
        Scene.from_dict({"mesh": {"sphere": {"base": "octahedron", "frequency": 7, "radius": 2}}}),
        Scene.from_dict({"mesh": {"sphere": {}, "simplify": {"faces": 500}}}),
    ],
    ids=["default", "rich", "no-lights-uv", "frequency", "simplify-faces"],
)


@SOME_SCENES
def test_to_dict_and_to_toml_round_trip(scene, tmp_path):
    assert Scene.from_dict(scene.to_dict()) == scene
    text = scene.to_toml()
    assert Scene.from_dict(tomllib.loads(text)) == scene
    scene.save(tmp_path / "out.toml")
    back = Scene.from_toml(tmp_path / "out.toml")
    assert back == scene and back.source == str(tmp_path / "out.toml")
    assert [p.name for p in tmp_path.iterdir()] == ["out.toml"]  # no temp file left behind


@SOME_SCENES
def test_identity_is_the_keys_off_their_defaults_and_reads_back(scene):
    assert Scene().identity() == {}
    assert Scene.from_dict(scene.identity()) == scene


def test_a_key_added_at_its_default_leaves_the_identity_as_it_was():
    """A study's row ids hash ``Scene.identity``: a key a later version adds to a table, at
    its default, must not change it (``--resume`` of an older study finds its rows)."""
    scene = Scene.from_dict({"render": {"shading": "flat"}, "fog": {"density": 0.5}})
    later = dataclasses.make_dataclass(
        "RenderSpec",
        [("later_key", float, dataclasses.field(default=0.5))],
        bases=(RenderSpec,),
        frozen=True,
    )
    grown = dataclasses.replace(scene, render=later(**dataclasses.asdict(scene.render)))
    assert "later_key" in grown.to_dict()["render"]
    assert grown.identity() == scene.identity()
    assert scene.identity()["render"] == {"shading": "flat"} and "image" not in scene.identity()


def test_toml_strings_are_escaped(tmp_path):
    s = Scene.from_dict({"mesh": {"path": str(tmp_path / 'we"ird\\näme\x7f\t.ply')}})
    assert Scene.from_dict(tomllib.loads(s.to_toml())) == s


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.name)
def test_every_example_scene_loads(path):
    s = Scene.from_toml(path)
    assert Scene.from_dict(s.to_dict()) == s


def test_example_scenes_are_there():
    names = {p.name for p in SCENES.glob("*.toml")}
    assert {"default.toml", "spot.toml", "three-lights.toml", "fog.toml", "two-sided.toml"} <= names
    d = Scene.from_toml(SCENES / "default.toml")
    assert d.mesh.sphere == SphereSpec("icosahedron", 3) and d.render.shading == "gouraud"
    assert d.material.shininess == 32.0 and d.lights[0].space == "world"
    assert SimplifySpec(faces=10).method == "fast"


def test_a_file_that_is_not_utf8_is_a_one_line_error(tmp_path):
    p = tmp_path / "latin1.toml"
    # "[material]\n# Glanz f" is 20 bytes; the 21st, latin-1 "ü", is no UTF-8
    p.write_bytes("[material]\n# Glanz f\xfcr die Kugel\nshininess = 8.0\n".encode("latin-1"))
    words = r"latin1\.toml: the scene file is not UTF-8 text \(byte 20 is 0xfc\); save it as UTF-8$"
    with pytest.raises(MeshlightError, match=words):
        Scene.from_toml(p)
