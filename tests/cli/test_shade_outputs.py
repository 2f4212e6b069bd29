"""``meshlight shade``'s outputs: --alpha, --bits 16, --aov (files and their normalisation),
and --json (one object on stdout, nothing else there)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image as PILImage

import meshlight
from meshlight_cli._aov_files import aov_pixels
from meshlight_cli.main import main

png = pytest.importorskip("png")  # pypng (the test extra): reads 16-bit PNGs exactly

SMALL = ["--size", "40x32"]


def read_png(path) -> np.ndarray:
    w, h, rows, info = png.Reader(filename=str(path)).asDirect()
    dtype = np.uint16 if info["bitdepth"] == 16 else np.uint8
    return np.array([np.asarray(r, dtype=dtype) for r in rows]).reshape(h, w, info["planes"])


def shade_json(argv, capsys) -> dict:
    assert main(["shade", *SMALL, *argv, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)  # the whole of stdout is the one object


def test_json_reports_the_figures(tmp_path, capsys):
    report = shade_json(["-o", str(tmp_path / "x.png")], capsys)
    size = {"image.width": 40, "image.height": 32}
    expect = meshlight.render(meshlight.default_scene().with_overrides(size))
    assert report["output"] == str(tmp_path / "x.png")
    assert (report["width"], report["height"], report["samples"]) == (40, 32, 1)
    assert report["coverage"] == float(expect.mask.mean())
    assert report["covered_pixels"] == int((expect.mask > 0).sum())
    assert set(report["timings_s"]) == {"build", "normals", "rasterize", "shade"}
    assert report["camera"]["eye"] == [0.0, 0.0, 4.0] and report["camera_fitted"] is False
    assert report["aovs"] == {}


def test_alpha_and_sixteen_bits(tmp_path, capsys):
    assert main(["shade", *SMALL, "--samples", "2", "--alpha", "-o", str(tmp_path / "a.png")]) == 0
    with PILImage.open(tmp_path / "a.png") as im:
        assert im.mode == "RGBA"
    assert main(["shade", *SMALL, "--bits", "16", "--alpha", "-o", str(tmp_path / "b.png")]) == 0
    rgba = read_png(tmp_path / "b.png")
    assert rgba.dtype == np.uint16 and rgba.shape == (32, 40, 4)
    assert set(np.unique(rgba[..., 3])) == {0, 65535}
    capsys.readouterr()
    assert main(["shade", "--alpha", "-o", str(tmp_path / "a.npy")]) == 2
    assert "PNG options" in capsys.readouterr().err
    assert main(["shade", "--aov", "depth,colour", "-o", str(tmp_path / "c.png")]) == 2
    assert "unknown output 'colour'" in capsys.readouterr().err
    assert not (tmp_path / "c.png").exists()


def test_aov_files_beside_the_image(tmp_path, capsys):
    out = tmp_path / "x.npy"
    report = shade_json(["-o", str(out), "--aov", "depth,normal,face"], capsys)
    scene = meshlight.default_scene().with_overrides({"image.width": 40, "image.height": 32})
    image = meshlight.render(scene, aovs=("depth", "normal", "face"))
    for name in ("depth", "normal", "face"):
        path = tmp_path / f"x.{name}.npy"
        assert report["aovs"][name] == str(path)
        assert np.array_equal(np.load(path), image.extras[name])
    # as PNGs: the normalisation the shade page documents
    report = shade_json(["-o", str(tmp_path / "x.png"), "--aov", "depth,normal,face,bands"], capsys)
    depth = read_png(tmp_path / "x.depth.png")
    covered = image.extras["face"] >= 0
    assert depth.dtype == np.uint16 and np.array_equal(depth[..., 1] == 65535, covered)
    assert depth[..., 0][covered].min() == 0 and depth[..., 0][covered].max() == 65535
    d = image.extras["depth"]
    nearest = np.unravel_index(np.argmin(np.where(covered, d, 2.0)), d.shape)
    assert depth[nearest][0] == 0
    normal = read_png(tmp_path / "x.normal.png")
    expect = np.floor((image.extras["normal"][covered] + 1) / 2 * 255 + 0.5)
    assert np.array_equal(normal[covered][:, :3], expect)
    face = read_png(tmp_path / "x.face.png").astype(np.int64)
    code = (face[..., 0] << 16) + (face[..., 1] << 8) + face[..., 2]
    assert np.array_equal(code - 1, image.extras["face"])
    from meshlight.analysis.metrics import band_map

    bands = band_map(image, meshlight.render_reference(scene))
    assert report["bands_full_scale"] == float(bands.max())
    assert np.array_equal(read_png(tmp_path / "x.bands.png")[..., 0], aov_pixels("bands", bands))


def test_bands_need_an_exact_reference(tmp_path, capsys):
    mesh = tmp_path / "m.ply"
    meshlight.save_mesh(meshlight.sphere("octahedron", level=2), mesh)
    argv = ["shade", *SMALL, "--mesh", str(mesh), "--aov", "bands", "-o", str(tmp_path / "m.png")]
    assert main(argv) == 1
    # (the error named mesh.path, not the flag that asked for a reference)
    assert capsys.readouterr().err.startswith("error: --aov bands: the exact reference needs")
    assert not (tmp_path / "m.png").exists()  # refused before the work
