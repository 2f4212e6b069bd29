"""``meshlight shade``: scene files, flag overrides, output formats, errors before work."""

from __future__ import annotations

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
    assert main(["shade", "-o", str(tmp_path / "no" / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["shade", "-o", str(tmp_path / "x.png"), "--sphere", "cube:2"]) == 2
    assert "mesh.sphere.base" in capsys.readouterr().err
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
