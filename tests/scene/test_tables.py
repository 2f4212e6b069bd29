"""Scene tables: OpenGL's defaults, validation messages (key + source), paths."""

from __future__ import annotations

import math
import tomllib

import pytest

from meshlight.errors import MeshlightError
from meshlight.scene import (
    GL_DEFAULT_LIGHT,
    Camera,
    Light,
    LightModel,
    Material,
    MeshSpec,
    RenderSpec,
    Scene,
    SphereSpec,
)


def test_defaults_are_opengl_and_the_format_card():
    s = Scene()
    assert s.version == 1
    assert s.mesh.sphere == SphereSpec("icosahedron", 3, None, 16, 32, 1.0)
    assert s.mesh.path is None and s.mesh.normals == "uniform" and s.mesh.crease_angle == 180.0
    assert s.mesh.simplify is None and s.mesh.refine_silhouette is None
    assert s.camera == Camera((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 30.0, 0.1, 100.0)
    assert (s.image.width, s.image.height, s.image.samples) == (512, 512, 1)
    assert s.image.background == (0.0, 0.0, 0.0, 1.0)
    assert s.render == RenderSpec("gouraud", "blinn-phong", "perspective", True)
    assert s.light_model == LightModel((0.2, 0.2, 0.2, 1.0), False, False)
    assert s.material == Material(
        (0.2, 0.2, 0.2, 1.0), (0.8, 0.8, 0.8, 1.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), 0.0
    )
    assert s.fog is None
    # no [[lights]]: GL_LIGHT0, a white headlight
    (light,) = s.lights
    assert light == GL_DEFAULT_LIGHT
    assert light.space == "eye" and light.position == (0.0, 0.0, 1.0, 0.0)
    assert light.ambient == (0.0, 0.0, 0.0, 1.0)
    assert light.diffuse == light.specular == (1.0, 1.0, 1.0, 1.0)
    assert light.spot_direction == (0.0, 0.0, -1.0)
    assert (light.spot_exponent, light.spot_cutoff) == (0.0, 180.0)
    assert light.attenuation == (1.0, 0.0, 0.0)
    assert Scene.from_dict({}) == s


def test_listed_lights_default_like_gl_light0_and_gl_light1():
    s = Scene.from_dict({"lights": [{}, {}, {"diffuse": [1, 0, 0]}]})
    first, second, third = s.lights
    assert first.space == "world"  # a listed light defaults to world space (the format card)
    assert first.diffuse == first.specular == (1.0, 1.0, 1.0, 1.0)
    assert second.diffuse == second.specular == (0.0, 0.0, 0.0, 1.0)
    assert third.diffuse == (1.0, 0.0, 0.0, 1.0) and third.specular == (0.0, 0.0, 0.0, 1.0)
    assert Scene.from_dict({"lights": []}).lights == ()


def test_colours_become_4_tuples_and_ints_become_floats():
    s = Scene.from_dict({"material": {"diffuse": [1, 0, 0], "shininess": 10}})
    assert s.material.diffuse == (1.0, 0.0, 0.0, 1.0)
    assert type(s.material.diffuse[0]) is float and type(s.material.shininess) is float
    assert Scene.from_dict({"material": {"diffuse": [1, 0, 0, 0.5]}}).material.diffuse[3] == 0.5


def test_back_material_is_its_own_table_with_gl_defaults_and_round_trips():
    assert Scene().back_material is None  # GL_FRONT_AND_BACK: the front material
    s = Scene.from_dict({"material": {"diffuse": [1, 0, 0]}, "back_material": {"shininess": 5}})
    assert s.back_material.diffuse == (0.8, 0.8, 0.8, 1.0)  # GL's default, not the front's
    assert s.back_material.shininess == 5.0
    assert Scene.from_dict(s.to_dict()) == s
    assert Scene.from_dict(tomllib.loads(s.to_toml())) == s


def test_sphere_level_frequency_and_uv():
    assert Scene.from_dict({"mesh": {"sphere": {"frequency": 5}}}).mesh.sphere.level is None
    uv = Scene.from_dict({"mesh": {"sphere": {"base": "uv", "stacks": 8}}}).mesh.sphere
    assert (uv.level, uv.frequency, uv.stacks, uv.slices) == (None, None, 8, 32)


BAD = [
    # (dict, key path in the message, words in the message)
    ({"lights": [{"spot_cutof": 10}]}, "lights[0].spot_cutof", "did you mean 'spot_cutoff'"),
    (
        {"lights": [{}, {"position": [0, 0, 1, 1], "spot_cutoff": 95}]},
        "lights[1].spot_cutoff",
        "180",
    ),
    ({"colour": 1}, "colour", "unknown key"),
    ({"mesh": {"sphere": {"levle": 2}}}, "mesh.sphere.levle", "'level'"),
    ({"image": {"width": 512.0}}, "image.width", "integer"),
    ({"image": {"width": True}}, "image.width", "integer"),
    ({"render": {"cull_backfaces": 1}}, "render.cull_backfaces", "true or false"),
    ({"material": {"shininess": True}}, "material.shininess", "number"),
    ({"material": {"shininess": "32"}}, "material.shininess", "number"),
    ({"material": {"diffuse": [1, 1]}}, "material.diffuse", "3 or 4"),
    ({"camera": {"eye": [0, 0, 4, 1]}}, "camera.eye", "3 numbers"),
    ({"material": {"shininess": 129}}, "material.shininess", "[0, 128]"),
    ({"back_material": {"difuse": [1, 0, 0]}}, "back_material.difuse", "did you mean 'diffuse'"),
    ({"back_material": {"shininess": 200}}, "back_material.shininess", "[0, 128]"),
    ({"color_material": {"mode": "ambiant"}}, "color_material.mode", "did you mean 'ambient'"),
    ({"color_material": {"mode": "shininess"}}, "color_material.mode", '"ambient_and_diffuse"'),
    ({"color_material": {"face": "both"}}, "color_material.face", '"front_and_back"'),
    ({"material": {"ambient": [0, -1, 0]}}, "material.ambient", "[0, 1e+06]"),
    ({"material": {"emission": [0, math.nan, 0]}}, "material.emission", "finite"),
    ({"camera": {"fovy": math.inf}}, "camera.fovy", "finite"),
    ({"lights": [{"position": [0, 0, 0, 0]}]}, "lights[0].position", "light with a zero direction"),
    ({"lights": [{"position": [1, 0, 0, 2]}]}, "lights[0].position", "w must be 0"),
    ({"lights": [{"position": [0, 0, 1]}]}, "lights[0].position", "4 numbers"),
    ({"lights": [{"spot_exponent": 200}]}, "lights[0].spot_exponent", "[0, 128]"),
    ({"lights": [{"spot_cutoff": 95}]}, "lights[0].spot_cutoff", "[0, 90] or be exactly 180"),
    (
        {"lights": [{"position": [0, 0, 0, 1], "spot_direction": [0, 0, 0]}]},
        "spot_direction",
        "zero",
    ),
    ({"lights": [{"attenuation": [0, 0, 0]}]}, "lights[0].attenuation", "not all zero"),
    ({"lights": [{"attenuation": [1, -1, 0]}]}, "lights[0].attenuation", ">= 0"),
    ({"lights": [{"space": "model"}]}, "lights[0].space", '"world" | "eye"'),
    ({"lights": {"position": [0, 0, 1, 0]}}, "lights", "list"),
    ({"version": 2}, "version", "version 1"),
    ({"image": {"width": 0}}, "image.width", "[1, 16384]"),
    ({"image": {"height": 100000}}, "image.height", "[1, 16384]"),
    ({"image": {"samples": 17}}, "image.samples", "[1, 16]"),
    ({"image": {"background": [2, 0, 0]}}, "image.background", "[0, 1]"),
    ({"camera": {"fovy": 180}}, "camera.fovy", "(0, 180)"),
    ({"camera": {"near": 0}}, "camera.near", "(0, inf)"),
    ({"camera": {"near": 5, "far": 1}}, "camera.far", "near < far"),
    ({"camera": {"eye": [1, 2, 3], "target": [1, 2, 3]}}, "camera.target", "differ"),
    ({"camera": {"up": [0, 0, -2]}}, "camera.up", "parallel"),
    ({"render": {"shading": "smooth"}}, "render.shading", '"flat" | "gouraud" | "phong"'),
    ({"mesh": {"sphere": {"base": "cube"}}}, "mesh.sphere.base", "icosahedron"),
    ({"mesh": {"sphere": {"level": 13}}}, "mesh.sphere.level", "[0, 12]"),
    ({"mesh": {"sphere": {"level": 1, "frequency": 2}}}, "mesh.sphere.frequency", "not both"),
    ({"mesh": {"sphere": {"frequency": 0}}}, "mesh.sphere.frequency", "[1, 4096]"),
    ({"mesh": {"sphere": {"base": "uv", "level": 2}}}, "mesh.sphere.level", "uv"),
    ({"mesh": {"sphere": {"base": "uv", "stacks": 1}}}, "mesh.sphere.stacks", "[2, 4096]"),
    ({"mesh": {"sphere": {"radius": 0}}}, "mesh.sphere.radius", "(0, 1e+15]"),
    # (1e308 overflowed to inf in the build: 'vertex positions contain NaN', no key named)
    ({"mesh": {"sphere": {"radius": 1e308}}}, "mesh.sphere.radius", "(0, 1e+15]"),
    ({"mesh": {"sphere": {}, "path": "a.ply"}}, "mesh.path", "not both"),
    ({"mesh": {"path": 3}}, "mesh.path", "file name"),
    ({"mesh": {"normals": "smooth"}}, "mesh.normals", '"angle"'),
    ({"mesh": {"path": "a.ply", "normals": "exact"}}, "mesh.normals", "sphere"),
    ({"mesh": {"normals": "file"}}, "mesh.normals", "mesh.path"),
    (
        {"mesh": {"path": "a.ply", "normals": "file", "simplify": {"ratio": 0.5}}},
        "mesh.normals",
        "cannot be used with mesh.simplify",
    ),
    ({"mesh": {"crease_angle": 190}}, "mesh.crease_angle", "[0, 180]"),
    ({"mesh": {"simplify": {"faces": 10, "ratio": 0.5}}}, "mesh.simplify.faces", "exactly one"),
    ({"mesh": {"simplify": {}}}, "mesh.simplify.faces", "exactly one"),
    ({"mesh": {"simplify": {"ratio": 1.5}}}, "mesh.simplify.ratio", "(0, 1]"),
    ({"mesh": {"simplify": {"faces": 10, "method": "qem"}}}, "mesh.simplify.method", "meshlab"),
    ({"mesh": {"simplify": 5}}, "mesh.simplify", "table"),
    ({"mesh": {"refine_silhouette": {"max_error_px": 0}}}, "refine_silhouette.max_error_px", "("),
    ({"fog": {"start": 2, "end": 2}}, "fog.end", "start != end"),
    ({"fog": {"mode": "exp", "density": -1}}, "fog.density", "[0, 1e+30]"),
    ({"fog": {"mode": "fast"}}, "fog.mode", "exp2"),
]


@pytest.mark.parametrize(("d", "key", "words"), BAD, ids=[b[1] for b in BAD])
def test_every_error_names_its_key_and_the_source(d, key, words):
    with pytest.raises(MeshlightError) as err:
        Scene.from_dict(d, source="my-scene.toml")
    msg = str(err.value)
    assert msg.startswith("my-scene.toml: ")
    assert key in msg and words in msg
    with pytest.raises(MeshlightError, match=r"^<dict>: "):
        Scene.from_dict(d)


def test_unknown_key_lists_the_valid_ones():
    with pytest.raises(MeshlightError) as err:
        Scene.from_dict({"material": {"shine": 3}})
    assert "shininess" in str(err.value) and "emission" in str(err.value)


def test_direct_construction_validates_too():
    with pytest.raises(MeshlightError, match=r"^<python>: light\.position: light with a zero"):
        Light(position=(0.0, 0.0, 0.0, 0.0))
    assert Material(diffuse=[1, 0, 0]).diffuse == (1.0, 0.0, 0.0, 1.0)
    assert MeshSpec(sphere={"level": 1}).sphere.level == 1


def test_relative_mesh_path_resolves_against_the_toml_folder(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    p = tmp_path / "sub" / "scene.toml"
    p.write_text('[mesh]\npath = "../model.ply"\nnormals = "file"\n')
    monkeypatch.chdir("/")
    s = Scene.from_toml(p)
    assert s.mesh.path == tmp_path / "model.ply"
    assert s.mesh.sphere is None and s.mesh.path.is_absolute()
    assert s.source == str(p)


def test_from_dict_path_resolves_against_base_dir_or_cwd(tmp_path, monkeypatch):
    d = {"mesh": {"path": "m/bunny.obj"}}
    assert Scene.from_dict(d, base_dir=tmp_path).mesh.path == tmp_path / "m" / "bunny.obj"
    monkeypatch.chdir(tmp_path)
    assert Scene.from_dict(d).mesh.path == tmp_path / "m" / "bunny.obj"
    absolute = {"mesh": {"path": str(tmp_path / "x.ply")}}
    assert Scene.from_dict(absolute, base_dir="/elsewhere").mesh.path == tmp_path / "x.ply"


def test_a_mesh_table_under_another_key_names_its_keys_there():
    # room for several objects: [mesh] checks speak of their own key path, whatever it is
    from meshlight.scene import build_table

    with pytest.raises(MeshlightError) as err:
        build_table(MeshSpec, {"sphere": {}, "path": "a.ply"}, "objects[1].mesh", origin="s")
    assert str(err.value) == (
        "s: objects[1].mesh.path: give objects[1].mesh.sphere or objects[1].mesh.path, not both"
    )
    with pytest.raises(MeshlightError, match=r"^s: objects\[0\]\.mesh\.sphere\.levle: unknown"):
        build_table(MeshSpec, {"sphere": {"levle": 1}}, "objects[0].mesh", origin="s")
