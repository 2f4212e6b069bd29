"""``meshlight shade``: scene files, flag overrides, output formats, errors before work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from meshlight.errors import MeshlightError
from meshlight_cli.main import main
from meshlight_cli.shade import parse_sphere


def test_shade_writes_a_png_of_the_requested_size(tmp_path, capsys):
    out = tmp_path / "ball.png"
    rc = main(["shade", "-o", str(out), "--sphere", "icosahedron:2", "--size", "64x48"])
    assert rc == 0
    with PILImage.open(out) as im:
        assert im.size == (64, 48) and im.mode == "RGB"
        rgb = np.asarray(im)
    assert rgb[24, 32].max() > 50 and rgb[0, 0].max() == 0  # a lit ball on black
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == str(out)
    assert "rasterize" in lines[1] and "shade" in lines[1]


def test_shade_reads_a_scene_and_flags_override_it(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(
        'version = 1\n[mesh]\nsphere = { base = "octahedron", level = 1 }\n'
        "[image]\nwidth = 20\nheight = 10\n"
    )
    out = tmp_path / "s.npy"
    argv = ["shade", str(scene), "-o", str(out), "--shading", "flat", "--samples", "2"]
    assert main(argv) == 0
    stack = np.load(out)
    assert stack.shape == (10, 20, 4)
    # flat shading of an 8-face octahedron: a handful of distinct colours inside
    inside = stack[..., 3] == 1.0
    assert 1 <= len(np.unique(stack[inside][:, 0].round(6))) <= 8
    # with --sphere overriding the file's mesh, and a frequency sphere
    assert main(["shade", str(scene), "-o", str(out), "--sphere", "octahedron:f5"]) == 0
    assert np.load(out).shape == (10, 20, 4)


def test_unknown_extension_fails_before_rendering(tmp_path, capsys):
    out = tmp_path / "x.jpg"
    assert main(["shade", "-o", str(out), "--size", "8x8"]) == 2
    assert "unknown image format" in capsys.readouterr().err
    assert not out.exists()
    assert main(["shade", "-o", str(tmp_path / "x.png"), "--size", "8by8"]) == 2
    assert "--size" in capsys.readouterr().err
    assert main(["shade", "-o", str(tmp_path / "no" / "x.png")]) == 1  # runtime: the folder
    assert "does not exist" in capsys.readouterr().err
    assert main(["shade", "-o", str(tmp_path / "x.png"), "--sphere", "cube:2"]) == 2
    assert "mesh.sphere.base" in capsys.readouterr().err
    # a mesh given as the scene (it was "bunny.ply: not valid TOML: Expected '='...")
    assert main(["shade", "bunny.PLY", "-o", str(tmp_path / "x.png")]) == 2
    assert "bunny.PLY: is a mesh, not a scene file (TOML); render it with --mesh bunny.PLY" in (
        capsys.readouterr().err
    )
    assert not any(tmp_path.iterdir())


def test_a_sphere_too_big_to_build_names_the_command_that_can(tmp_path, capsys):
    """The face limit's message said "(command line: --max-faces)" in commands that have no
    such flag (shade, info, a study's rows); only subdivide has it."""
    assert main(["shade", "--sphere", "icosahedron:12", "-o", str(tmp_path / "x.png")]) == 1
    err = capsys.readouterr().err
    assert "more than max_faces = 33,554,432" in err and "(meshlight subdivide --max-faces)" in err
    assert "command line: --max-faces" not in err and not any(tmp_path.iterdir())


def test_shadow_flags_the_ray_tracer_would_ignore_are_usage_errors(tmp_path, capsys):
    """--method raytrace with --shadows map or none rendered shadow rays all the same."""
    for shadows, words in (("map", 'render.shadows: is "map"'), ("none", "--shadows none:")):
        argv = [
            "shade",
            "--method",
            "raytrace",
            "--shadows",
            shadows,
            "-o",
            str(tmp_path / "x.png"),
        ]
        assert main(argv) == 2
        assert words in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_sphere_specs():
    assert parse_sphere("icosahedron:3") == {"base": "icosahedron", "level": 3}
    assert parse_sphere("octahedron:f5") == {"base": "octahedron", "frequency": 5}
    assert parse_sphere("uv:16x32") == {"base": "uv", "stacks": 16, "slices": 32}
    assert parse_sphere("tetrahedron") == {"base": "tetrahedron"}
    with pytest.raises(MeshlightError, match="--sphere"):
        parse_sphere("icosahedron:three")


def test_shade_renders_a_mesh_file_with_normal_and_reflection_flags(tmp_path, capsys):
    from meshlight.geometry.sphere import sphere
    from meshlight.io import save_mesh

    save_mesh(sphere("icosahedron", level=2), tmp_path / "ball.ply")
    out = tmp_path / "m.npy"
    argv = ["shade", "-o", str(out), "--mesh", str(tmp_path / "ball.ply"), "--size", "24x24"]
    assert main([*argv, "--normals", "area", "--reflection", "phong"]) == 0
    a = np.load(out)
    assert main([*argv, "--shading", "flat"]) == 0
    b = np.load(out)
    assert (a[..., 3] == b[..., 3]).all() and a[..., 3].sum() > 100
    assert not np.allclose(a[..., :3], b[..., :3])  # smooth and faceted differ


SCENES = Path(__file__).resolve().parents[2] / "data" / "scenes"


@pytest.mark.parametrize("name", sorted(p.name for p in SCENES.glob("*.toml")))
def test_every_example_scene_renders_as_the_library_renders_it(tmp_path, capsys, name):
    # the simplified and silhouette-refined scenes included (issue 5): shade runs the scene
    # file as it is, simplification and refinement too, only the size overridden
    from meshlight.assembly import prepare_mesh, render
    from meshlight.scene import Scene

    out = tmp_path / "x.npy"
    assert main(["shade", str(SCENES / name), "-o", str(out), "--size", "160x160"]) == 0
    size = {"image.width": 160, "image.height": 160}  # refinement shows at this size
    scene = Scene.from_toml(SCENES / name).with_overrides(size)
    expect = render(scene)
    got = np.load(out)
    assert np.array_equal(got[..., :3], expect.rgb) and np.array_equal(got[..., 3], expect.mask)
    assert expect.mask.sum() > 1000
    if scene.mesh.refine_silhouette is not None:  # the refinement really ran
        plain = scene.with_overrides({"mesh.refine_silhouette": None})
        assert prepare_mesh(scene).n_faces > prepare_mesh(plain).n_faces


def test_a_mesh_without_a_scene_is_framed(tmp_path, capsys):
    # a small ball far off the default camera's axis: the default camera sees nothing; the
    # fitted one centres it and fills the view as the default sphere does
    from meshlight.geometry.sphere import sphere
    from meshlight.io import save_mesh
    from meshlight.mesh import Mesh

    ball = sphere("icosahedron", level=4)
    save_mesh(Mesh(ball.vertices * 0.1 + [5.0, 2.0, -3.0], ball.faces), tmp_path / "b.ply")
    out = tmp_path / "b.npy"
    argv = ["shade", "-o", str(out), "--mesh", str(tmp_path / "b.ply"), "--size", "64x48"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[2].startswith("camera: eye [5, 2, ") and "target [5, 2, -3]" in lines[2]
    mask = np.load(out)[..., 3]
    rows, cols = np.nonzero(mask)
    assert abs(rows.mean() + 0.5 - 24) < 0.2 and abs(cols.mean() + 0.5 - 32) < 0.2
    # the ball's outline: angle asin(r / d) with d = 4 r (fovy 30 on the narrower side)
    radius_px = 24 * np.tan(np.arcsin(1 / 4)) / np.tan(np.radians(15))
    assert abs(np.sqrt(mask.sum() / np.pi) - radius_px) < 0.5
    # with a scene file the scene's camera stays unless --fit asks
    scene = tmp_path / "s.toml"
    scene.write_text("[image]\nwidth = 64\nheight = 48\n")
    assert main(["shade", str(scene), "-o", str(out), "--mesh", str(tmp_path / "b.ply")]) == 0
    assert np.load(out)[..., 3].sum() == 0 and len(capsys.readouterr().out.splitlines()) == 2
    assert (
        main(["shade", str(scene), "-o", str(out), "--mesh", str(tmp_path / "b.ply"), "--fit"]) == 0
    )
    assert np.array_equal(np.load(out)[..., 3], mask)


def test_fit_before_refinement_frames_the_sphere_analytically(tmp_path, capsys):
    out = tmp_path / "r.png"
    argv = ["shade", str(SCENES / "refined-phong.toml"), "-o", str(out), "--size", "32x32"]
    assert main([*argv, "--fit"]) == 0
    camera = capsys.readouterr().out.splitlines()[2]
    assert camera.startswith("camera: eye [0, 0, 4], target [0, 0, 0]")  # the default's framing


@pytest.mark.parametrize(
    ("flags", "overrides"),
    [
        (["--shading", "flat"], {"render.shading": "flat"}),
        (["--shading", "phong"], {"render.shading": "phong"}),
        (["--reflection", "phong"], {"render.reflection": "phong"}),
        (["--normals", "area"], {"mesh.normals": "area"}),
        (["--normals", "exact"], {"mesh.normals": "exact"}),
        (["--samples", "3"], {"image.samples": 3}),
        (["--size", "40x30"], {"image.width": 40, "image.height": 30}),
        (["--sphere", "octahedron:2"], {"mesh.sphere": {"base": "octahedron", "level": 2}}),
        (["--sphere", "uv:6x9"], {"mesh.sphere": {"base": "uv", "stacks": 6, "slices": 9}}),
        (["--method", "raytrace"], {"render.method": "raytrace", "render.shading": "phong"}),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_each_flag_overrides_its_scene_key(tmp_path, capsys, flags, overrides):
    # the CLI's image is the library's for the scene with that key set, and not without it
    from meshlight.assembly import render
    from meshlight.scene import Scene

    scene_file = tmp_path / "s.toml"
    base = Scene.from_toml(SCENES / "default.toml").with_overrides(
        {"image.width": 36, "image.height": 28, "mesh.sphere.level": 2}
    )
    base.save(scene_file)
    out = tmp_path / "x.npy"
    assert main(["shade", str(scene_file), "-o", str(out), *flags]) == 0
    got = np.load(out)
    expect = render(base.with_overrides(overrides))
    assert np.array_equal(got[..., :3], expect.rgb) and np.array_equal(got[..., 3], expect.mask)
    plain = render(base)
    assert plain.rgb.shape != expect.rgb.shape or not np.array_equal(plain.rgb, expect.rgb)


@pytest.mark.parametrize("method", ["map", "ray"])
def test_shadows_flag_casts_a_spheres_shadow_on_a_floor(tmp_path, capsys, method):
    """--shadows map|ray: the library's image for render.shadows set, darker than without."""
    from meshlight.assembly import render
    from meshlight.geometry.sphere import sphere
    from meshlight.io import save_mesh
    from meshlight.mesh import Mesh
    from meshlight.scene import Scene

    ball = sphere(level=2, radius=0.5)
    V = np.concatenate(
        [ball.vertices + (0.0, 0.7, 0.0), [[-2, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]]]
    )
    n = len(ball.vertices)
    F = np.concatenate([ball.faces, np.array([[0, 2, 1], [0, 3, 2]]) + n])
    mesh_file = save_mesh(Mesh(V, F), tmp_path / "ball-floor.ply")
    scene = Scene.from_dict(
        {
            "mesh": {"path": str(mesh_file), "normals": "angle"},
            "image": {"width": 48, "height": 48},
            "camera": {"eye": [0.0, 2.5, 4.0], "target": [0.0, 0.3, 0.0], "fovy": 40.0},
            "lights": [{"position": [0.3, 1.0, 0.2, 0.0]}],
            "shadow_map": {"size": 128},
        }
    )
    scene.save(tmp_path / "s.toml")
    out = tmp_path / "x.npy"
    assert main(["shade", str(tmp_path / "s.toml"), "-o", str(out), "--shadows", method]) == 0
    got = np.load(out)[..., :3]
    want = render(scene.with_overrides({"render.shadows": method})).rgb
    plain = render(scene).rgb
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert (plain - got).max() > 0.3 and (got - plain).max() <= 1e-6
