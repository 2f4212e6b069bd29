"""Image metrics on synthetic images with known answers."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from meshlight.analysis import metrics
from meshlight.errors import MeshlightError
from meshlight.renderer.reference import render_reference
from meshlight.scene import Scene

SIZE = 128


def disc_scene(radius_px, samples=1, size=SIZE):
    """An on-axis sphere whose outline is a circle of radius_px about the image centre."""
    f_px = size / 2 / math.tan(math.radians(15.0))
    r = 4.0 * math.sin(math.atan(radius_px / f_px))
    return Scene().replace(
        image={"width": size, "height": size, "samples": samples}, mesh={"sphere": {"radius": r}}
    )


def disc_mask(radius_px, dx=0.0, samples=1, size=SIZE):
    """Coverage of a disc centred at (size / 2 + dx, size / 2), sampled as the renderers do."""
    s = samples
    y, x = (np.mgrid[0 : size * s, 0 : size * s] + 0.5) / s
    inside = (x - size / 2 - dx) ** 2 + (y - size / 2) ** 2 <= radius_px**2
    return inside.reshape(size, s, size, s).mean(axis=(1, 3))


@pytest.fixture(scope="module")
def disc():
    ref = render_reference(disc_scene(40.5))
    assert ref.outline.radius_px == pytest.approx(40.5, rel=1e-12)
    return ref


# --- silhouette ------------------------------------------------------------------------------


def test_exact_disc_has_zero_silhouette_error(disc):
    out = metrics.silhouette_error(disc_mask(40.5), disc.outline)
    assert out == {"silhouette_mean_px": 0.0, "silhouette_max_px": 0.0}
    assert metrics.silhouette_error(disc.mask, disc.outline)["silhouette_max_px"] == 0.0


def test_disc_shifted_by_one_pixel_has_silhouette_error_one(disc):
    # odd size, integer radius: the pixel centre (64.5 + 1 + 40, 64.5) lies on the shifted
    # outline, 1 px outside the true one
    ref = render_reference(disc_scene(40.0, size=129))
    out = metrics.silhouette_error(disc_mask(40.0, dx=1.0, size=129), ref.outline)
    assert out["silhouette_max_px"] == pytest.approx(1.0, abs=1e-3)
    assert out["silhouette_mean_px"] == pytest.approx(2.0 / math.pi, rel=0.02)
    out = metrics.silhouette_error(disc_mask(40.5, dx=1.0), disc.outline)
    assert 0.99 <= out["silhouette_max_px"] <= 1.0 + 1e-3
    # the area between two unit-shifted circles over the perimeter: mean |cos| = 2 / pi
    assert out["silhouette_mean_px"] == pytest.approx(2.0 / math.pi, rel=0.02)


def test_generic_shift_gives_at_most_the_shift():
    ref = render_reference(disc_scene(37.3))
    for dx in (0.3, 1.0, 2.0):
        out = metrics.silhouette_error(disc_mask(37.3, dx=dx), ref.outline)
        assert dx - 0.1 <= out["silhouette_max_px"] <= dx + 1e-3
        assert out["silhouette_mean_px"] == pytest.approx(2.0 / math.pi * dx, rel=0.05)


def test_supersampled_coverage_fractions():
    s = 4
    ref = render_reference(disc_scene(40.5, samples=s))
    assert metrics.silhouette_error(ref.mask, ref.outline, s)["silhouette_max_px"] == 0.0
    shifted = metrics.silhouette_error(disc_mask(40.5, dx=1.0, samples=s), ref.outline, s)
    assert 0.98 <= shifted["silhouette_max_px"] <= 1.0 + 1e-3
    assert shifted["silhouette_mean_px"] == pytest.approx(2.0 / math.pi, rel=0.01)
    grown = metrics.silhouette_error(disc_mask(41.0, samples=s), ref.outline, s)
    # a uniform dilation by 0.5 px moves every point of the outline by 0.5 px
    assert grown["silhouette_mean_px"] == pytest.approx(0.5, rel=0.02)
    assert 0.5 - 1.0 / s <= grown["silhouette_max_px"] <= 0.5 + 1e-3


def test_coverage_difference_against_a_finer_mask():
    fine, coarse = disc_mask(40.0, samples=4), disc_mask(39.0, samples=4)
    assert metrics.outline_length(fine) == pytest.approx(2 * math.pi * 40.0, rel=0.01)
    out = metrics.coverage_difference(coarse, fine)
    assert out["symmetric_difference_px2"] == pytest.approx(math.pi * (40**2 - 39**2), rel=5e-3)
    assert out["silhouette_mean_px"] == pytest.approx(79.0 / 80.0, rel=0.015)
    exact = metrics.coverage_difference(coarse, fine, outline_length_px=2 * math.pi * 40)
    assert exact["silhouette_mean_px"] == pytest.approx(79.0 / 80.0, rel=5e-3)
    assert metrics.coverage_difference(fine, fine)["silhouette_mean_px"] == 0.0


# --- shading ---------------------------------------------------------------------------------


def test_shading_error_in_255ths():
    ref = np.full((4, 5, 3), 0.5)
    img = ref.copy()
    img[0, :, 0] += 3.0 / 255.0  # 5 pixels off by 3 levels in red
    img[1, 0, 2] -= 4.0 / 255.0  # one off by -4 in blue
    interior = np.ones((4, 5), dtype=bool)
    interior[3] = False  # 15 interior pixels, 45 values
    img[3] = 0.0  # outside the mask: ignored
    out = metrics.shading_error(img, ref, interior)
    assert out["shading_rms"] == pytest.approx(math.sqrt((5 * 9 + 16) / 45.0))
    assert out["shading_max"] == pytest.approx(4.0)
    assert out["shading_rms_r"] == pytest.approx(math.sqrt(45 / 15.0))
    assert out["shading_rms_g"] == 0.0
    assert out["shading_rms_b"] == pytest.approx(4.0 / math.sqrt(15.0))
    values = np.sort(np.r_[np.full(5, 3.0), 4.0, np.zeros(39)])
    assert out["shading_p99"] == pytest.approx(np.percentile(values, 99))


def test_interior_mask_needs_full_coverage_and_n_dot_v():
    rgb = np.full((3, 3, 3), 0.5)
    ref = SimpleNamespace(
        rgb=rgb,
        mask=np.array([[1, 1, 1], [1, 1, 0.5], [0, 1, 1.0]]),
        n_dot_v=np.array([[0.9, 0.3, 0.29], [0.5, 0.5, 0.5], [0.5, 0.5, 0.5]]),
    )
    img = SimpleNamespace(rgb=rgb, mask=np.array([[1, 1, 1], [1, 0.75, 1], [1, 1, 1.0]]))
    expected = [[True, True, False], [True, False, False], [False, True, True]]
    np.testing.assert_array_equal(metrics.interior_mask(img, ref), expected)
    as_image = SimpleNamespace(rgb=rgb, mask=ref.mask, extras={"n_dot_v": ref.n_dot_v})
    np.testing.assert_array_equal(metrics.interior_mask(img, as_image), expected)


# --- highlight -------------------------------------------------------------------------------


def blob(x0, y0, peak, shape=(60, 80), sigma=3.0):
    y, x = np.mgrid[0 : shape[0], 0 : shape[1]] + 0.5
    v = 0.1 + peak * np.exp(-((x - x0) ** 2 + (y - y0) ** 2) / (2 * sigma**2))
    return np.repeat(v[:, :, None], 3, axis=2)


def test_highlight_error_position_and_value():
    interior = np.ones((60, 80), dtype=bool)
    out = metrics.highlight_error(blob(43.5, 30.5, 0.7), blob(40.5, 26.5, 0.8), interior)
    assert out["highlight_position_px"] == pytest.approx(5.0, abs=1e-12)  # (3, 4) apart
    assert out["highlight_value_diff"] == pytest.approx(-25.5)  # 0.7 - 0.8 = -25.5 / 255
    sub = metrics.highlight_error(blob(41.2, 26.5, 0.8), blob(40.5, 26.5, 0.8), interior)
    assert sub["highlight_position_px"] == pytest.approx(0.7, abs=0.05)  # sub-pixel peak
    flat = blob(40.5, 26.5, 0.8)
    flat[20:24, 30:36] = 0.95  # a flat-shaded face: the plateau's centroid (33, 22)
    out = metrics.highlight_error(flat, blob(40.5, 26.5, 0.8), interior)
    assert out["highlight_position_px"] == pytest.approx(math.hypot(40.5 - 33, 26.5 - 22))


# --- compare and validation ------------------------------------------------------------------


def test_compare_reference_with_itself(disc):
    out = metrics.compare(disc, disc, disc_scene(40.5), ppd=30)
    assert out["width"] == SIZE and out["height"] == SIZE and out["samples"] == 1
    assert out["ppd"] == 30.0 and out["radius_px"] == pytest.approx(40.5)
    assert out["interior_px"] == int(((disc.n_dot_v >= 0.3) & (disc.mask == 1)).sum())
    for key in ("shading_rms", "shading_max", "sbc_max", "sbc_p999", "silhouette_max_px"):
        assert out[key] == 0.0
    assert out["highlight_position_px"] == 0.0 and out["highlight_value_diff"] == 0.0


def test_compare_sees_a_brighter_image(disc):
    brighter = SimpleNamespace(rgb=np.clip(disc.rgb + 2.0 / 255.0, 0, 1), mask=disc.mask)
    out = metrics.compare(brighter, disc, disc_scene(40.5))
    assert out["shading_rms"] == pytest.approx(2.0, abs=1e-9)
    assert out["highlight_value_diff"] == pytest.approx(2.0, abs=1e-9)
    assert out["sbc_max"] > 0.0  # the covered region's luminance edge at the rim


def test_metric_inputs_are_validated(disc):
    interior = metrics.interior_mask(disc, disc)
    with pytest.raises(MeshlightError, match="differ in size"):
        metrics.shading_error(disc.rgb[:-1], disc.rgb, interior)
    bad = disc.rgb.copy()
    bad[60, 60, 0] = np.nan
    with pytest.raises(MeshlightError, match="NaN"):
        metrics.shading_error(bad, disc.rgb, interior)
    with pytest.raises(MeshlightError, match="empty"):
        metrics.shading_error(disc.rgb, disc.rgb, np.zeros_like(interior))
    with pytest.raises(MeshlightError, match="interior mask has shape"):
        metrics.highlight_error(disc.rgb, disc.rgb, interior[:-1])
    with pytest.raises(MeshlightError, match=r"\[0, 1\]"):
        metrics.silhouette_error(disc.mask * 2.0, disc.outline)
    with pytest.raises(MeshlightError, match="shape"):
        metrics.silhouette_error(disc.mask[:, :-1], disc.outline)
    with pytest.raises(MeshlightError, match="coverage mask"):
        metrics.compare(disc.rgb, disc, disc_scene(40.5))


def test_compare_with_kept_reference_arrays_is_compare_bit_for_bit(disc):
    rng = np.random.default_rng(5)
    image = SimpleNamespace(
        rgb=np.clip(disc.rgb + rng.normal(0, 0.01, disc.rgb.shape), 0, 1), mask=disc.mask
    )
    scene = disc_scene(40.5)
    fresh, bands = metrics.compare_with_band_map(image, disc, scene)
    arrays = metrics.ReferenceArrays.of(disc)
    for _ in range(2):  # the arrays are only read: a second row sees the same
        kept, kept_bands = metrics.compare_with_band_map(image, disc, scene, arrays=arrays)
        assert kept == fresh and np.array_equal(kept_bands, bands)
    # begun with its filterings behind, finished later: the same, in the same key order
    finish = metrics.start_compare(image, disc, scene, arrays=arrays, behind=True)
    late, late_bands = finish()
    assert list(late.items()) == list(fresh.items()) and np.array_equal(late_bands, bands)
    assert fresh["shading_rms"] > 0 and fresh["sbc_max"] > 0
