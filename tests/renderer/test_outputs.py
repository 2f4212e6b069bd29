"""Image outputs: PNG with alpha from the coverage, 16-bit PNG (read back by pypng, an
independent decoder), and the AOVs (depth, normal, face) checked against Embree's ray
casting through the same pixel centres."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image as PILImage

import meshlight
from meshlight.camera import CameraMatrices
from meshlight.errors import MeshlightError
from meshlight.renderer.image import Image, to_uint8, to_uint16
from meshlight.renderer.png import encode_png

png = pytest.importorskip("png")  # pypng (the test extra)


def read_png(path) -> tuple[np.ndarray, dict]:
    """(H, W, planes) uint8/uint16 pixels and pypng's info, by pypng."""
    w, h, rows, info = png.Reader(filename=str(path)).asDirect()
    dtype = np.uint16 if info["bitdepth"] == 16 else np.uint8
    a = np.array([np.asarray(r, dtype=dtype) for r in rows]).reshape(h, w, info["planes"])
    return a, info


def scene(**over):
    base = {"image.width": 48, "image.height": 40, "image.background": [0.2, 0.4, 0.6]}
    return meshlight.default_scene().with_overrides({**base, **over})


@pytest.fixture(scope="module")
def soft():
    return meshlight.render(scene(**{"image.samples": 3}))


@pytest.mark.parametrize("bits", [8, 16])
def test_quantisation_is_the_floor_of_v_times_top_plus_a_half_after_clamping(bits):
    # to_uint8 / to_uint16 clamp in place of a float floor: the same integers, at the ends,
    # at the halves, out of range, in float32, in any layout (an rgb view of rgba, a mask)
    top, dtype = (255.0, np.uint8) if bits == 8 else (65535.0, np.uint16)
    quantise = to_uint8 if bits == 8 else to_uint16
    edges = [0.0, -0.0, 1.0, 0.5, 1 + 1e-12, -1e-300, 1e300, -1.7e308, np.inf, -np.inf]
    halves = (np.arange(int(top)) + 0.5) / top
    values = np.concatenate([edges, halves, np.nextafter(halves, 2), np.nextafter(halves, -1)])
    rgba = np.random.default_rng(3).uniform(-0.2, 1.2, (33, 17, 4))
    for v in (
        values,
        np.clip(values, -1e30, 1e30).astype(np.float32),
        rgba[..., :3],
        rgba[..., 3],
        rgba,
        np.float64(0.3),
    ):
        want = np.floor(np.clip(v, 0.0, 1.0) * top + 0.5).astype(dtype)
        got = quantise(v)
        assert got.dtype == dtype and got.shape == np.shape(v) and np.array_equal(got, want)
    assert quantise(np.zeros((0, 3))).shape == (0, 3)


def test_encoder_round_trips_through_pypng(tmp_path):
    rng = np.random.default_rng(1)
    for dtype in (np.uint8, np.uint16):
        for planes in (1, 2, 3, 4):
            a = rng.integers(0, np.iinfo(dtype).max + 1, size=(7, 5, planes)).astype(dtype)
            (tmp_path / "x.png").write_bytes(encode_png(a))
            got, info = read_png(tmp_path / "x.png")
            assert info["bitdepth"] == 8 * a.itemsize and info["alpha"] == (planes in (2, 4))
            assert np.array_equal(got, a)
    with pytest.raises(MeshlightError, match="uint8 or uint16"):
        encode_png(np.zeros((2, 2, 3)))


def test_alpha_png_is_the_coverage_and_composites_back(soft, tmp_path):
    path = soft.save(tmp_path / "a.png", alpha=True)
    with PILImage.open(path) as im:
        assert im.mode == "RGBA"
        rgba = np.asarray(im)
    assert np.array_equal(rgba[..., 3], to_uint8(soft.mask))
    partial = (soft.mask > 0) & (soft.mask < 1)
    assert partial.sum() > 50  # the outline is anti-aliased: alpha really varies
    # straight colour over the scene's background gives the render back (1/255: rounding)
    c, a = rgba[..., :3] / 255.0, rgba[..., 3:] / 255.0
    over = c * a + (1 - a) * np.array([0.2, 0.4, 0.6])
    assert np.abs(over - soft.rgb).max() <= 1.0 / 255 + 1e-12
    assert (rgba[soft.mask == 0] == 0).all()
    back = Image.load(path)
    assert np.array_equal(back.mask, rgba[..., 3] / 255.0)


def test_alpha_without_supersampling_keeps_the_colours_exactly(tmp_path):
    hard = meshlight.render(scene())
    with PILImage.open(hard.save(tmp_path / "h.png", alpha=True)) as im:
        rgba = np.asarray(im)
    covered = hard.mask == 1
    assert np.array_equal(rgba[covered][:, :3], to_uint8(hard.rgb)[covered])
    assert set(np.unique(rgba[..., 3])) == {0, 255}


def test_sixteen_bit_png_holds_sixteen_bits(soft, tmp_path):
    got, info = read_png(soft.save(tmp_path / "s.png", bits=16))
    assert info["bitdepth"] == 16 and info["planes"] == 3
    assert np.array_equal(got, to_uint16(soft.rgb))
    got, info = read_png(soft.save(tmp_path / "t.png", bits=16, alpha=True))
    assert info["planes"] == 4 and np.array_equal(got[..., 3], to_uint16(soft.mask))
    # the 8-bit file is Pillow's, unchanged: its values are the 16-bit ones rounded to 8
    with PILImage.open(soft.save(tmp_path / "e.png")) as im:
        assert np.array_equal(np.asarray(im), to_uint8(soft.rgb))


def test_npy_refuses_png_options(soft, tmp_path):
    with pytest.raises(MeshlightError, match="PNG options"):
        soft.save(tmp_path / "x.npy", alpha=True)
    with pytest.raises(MeshlightError, match="8 or 16"):
        soft.save(tmp_path / "x.png", bits=12)


def test_aovs_only_when_asked_and_the_colours_unchanged():
    plain = meshlight.render(scene())
    assert plain.extras == {}
    with_aovs = meshlight.render(scene(), aovs=("depth", "normal", "face"))
    assert np.array_equal(plain.rgb, with_aovs.rgb) and np.array_equal(plain.mask, with_aovs.mask)
    assert set(with_aovs.extras) == {"depth", "normal", "face"}
    s2 = meshlight.render(scene(**{"image.samples": 2}), aovs=["face"])
    assert s2.extras["face"].shape == (80, 96)  # at the samples
    with pytest.raises(MeshlightError, match="unknown output 'colour'"):
        meshlight.render(scene(), aovs=["colour"])
    # one name is one output (it was taken letter by letter: "unknown output 'd'")
    assert set(meshlight.render(scene(), aovs="depth").extras) == {"depth"}


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda s: meshlight.render(s, renderer=3), "renderer must be a meshlight Renderer"),
        (lambda s: meshlight.render(s, timings=[]), "timings must be a dict"),
        (lambda s: meshlight.render(s, max_samples=None), r"max_samples must be a number.*None"),
        (lambda s: meshlight.render(s, max_samples="1e6"), r"max_samples must be a number"),
        (lambda s: meshlight.render(s, max_samples=True), r"max_samples must be a number"),
        (lambda s: meshlight.render(s, aovs=3), "aovs: give a list of output names"),
        # (it was 'mesh must be a meshlight Mesh or a trimesh.Trimesh, got builtins.str')
        (lambda s: meshlight.render("scene.toml"), r"scene\.toml is a path.*Scene\.from_toml"),
        (lambda s: meshlight.Renderer(tuning=3), "tuning must be a meshlight Tuning, got int"),
        (lambda s: meshlight.Renderer(pool=3), "pool must be a BufferPool or None"),
        (lambda s: meshlight.fit_camera(s, np.zeros((3, 2))), r"shape \(n, 3\), got \(3, 2\)"),
        (lambda s: meshlight.fit_camera(s, np.array([[np.nan, 0, 0], [1, 1, 1.0]])), "NaN"),
        (lambda s: meshlight.fit_camera(s, np.array([["a", "b", "c"]])), "real numbers"),
    ],
)
def test_wrong_arguments_to_render_are_one_line_errors(call, match):
    """Arguments of the wrong kind were AttributeErrors from deep inside ('int' object has
    no attribute 'empty'), or a misleading message (NaN vertices: 'too large or too small
    to frame', a (3, 2) array: 'all the vertices coincide')."""
    with pytest.raises(MeshlightError, match=match):
        call(scene())


def test_aovs_agree_with_ray_casting():
    """Face, depth and normal at every pixel centre against Embree's hits on the same mesh:
    the same face except where a pixel centre lies within float32 of an edge; the window
    depth of the hit point to 1e-5 and the interpolated normal to 1e-3: the rasterizer's
    planes pass through the corners snapped to 1/256 pixel, as GL's do, which moves each
    pixel's point on its face by up to a few 1e-4 scene units here (measured: depth 5e-6,
    normal 6.4e-4)."""
    from meshlight.renderer.raycast import RayScene, engine_available

    ok, why = engine_available()
    if not ok:
        pytest.skip(why)
    sc = scene(**{"render.shading": "phong"})
    image = meshlight.render(sc, aovs=("depth", "normal", "face"))
    mesh = meshlight.prepare_mesh(sc)
    cam = CameraMatrices.from_camera(sc.camera, sc.image.width, sc.image.height)
    origin, dirs = cam.pixel_rays()
    rays = RayScene(mesh)
    hits = rays.intersect(origin, dirs, precise=True)
    face = image.extras["face"]
    assert np.array_equal(face >= 0, hits.hit) and np.array_equal(face >= 0, image.mask > 0)
    same = hits.hit & (face == hits.face)
    assert same.sum() >= hits.hit.sum() - 8  # edge ties only
    points = rays.points(hits)[same]
    z = cam.to_eye(points)[:, 2]
    clip_z = cam.projection[2, 2] * z + cam.projection[2, 3]
    window = (clip_z / -z + 1.0) / 2.0
    assert np.abs(image.extras["depth"][same] - window).max() < 1e-5
    assert (image.extras["depth"][~hits.hit] == 1.0).all()
    normal = image.extras["normal"]
    assert np.abs(normal[same] - rays.shading_normals(hits)[same]).max() < 1e-3
    assert (normal[~hits.hit] == 0).all()


def test_reference_images_save_with_alpha_over_their_background(tmp_path):
    ref = meshlight.render_reference(scene(**{"image.samples": 2}))
    with PILImage.open(ref.save(tmp_path / "r.png", alpha=True)) as im:
        rgba = np.asarray(im) / 255.0
    over = rgba[..., :3] * rgba[..., 3:] + (1 - rgba[..., 3:]) * np.array([0.2, 0.4, 0.6])
    assert np.abs(over - ref.rgb).max() <= 1.0 / 255 + 1e-12


def test_image_files_that_cannot_be_read_and_mismatched_arrays_are_one_line_errors(tmp_path):
    """Image.load of a file that is not a PNG, a cut PNG or a .npy of pickled objects raised
    Pillow's UnidentifiedImageError, OSError('image file is truncated') or NumPy's
    ValueError; an Image of rgb (4, 4, 3) and mask (3, 3) was accepted, and its save(alpha=
    True) failed in a broadcast."""
    good = meshlight.render(scene()).save(tmp_path / "good.png")
    (tmp_path / "cut.png").write_bytes(good.read_bytes()[:100])
    (tmp_path / "junk.png").write_bytes(b"junk")
    np.save(tmp_path / "objects.npy", np.array([None, 1], dtype=object), allow_pickle=True)
    for name, why in (
        ("junk.png", "not a PNG file"),
        ("cut.png", "truncated"),
        ("objects.npy", "Object arrays cannot be loaded"),
    ):
        with pytest.raises(MeshlightError, match=rf"{name}: cannot read it as .*{why}"):
            meshlight.Image.load(tmp_path / name)
    with pytest.raises(MeshlightError, match=r"rgb must have shape \(H, W, 3\) and mask"):
        meshlight.Image(rgb=np.zeros((4, 4, 3)), mask=np.zeros((3, 3)))
    assert meshlight.Image.load(good).rgb.shape == (scene().image.height, scene().image.width, 3)
