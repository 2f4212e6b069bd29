"""Spurious band contrast on synthetic images whose answer is computed by hand (erf, exp)."""

import math

import numpy as np
import pytest

from meshlight.analysis import behind, sbc
from meshlight.errors import MeshlightError

H, W, INSET = 100, 240, 45  # INSET > 4 surround sigmas (largest tested: 3 * 3.54 px)
COLS = np.arange(W) + 0.5  # pixel-centre x
INTERIOR = np.zeros((H, W), dtype=bool)
INTERIOR[INSET:-INSET, INSET:-INSET] = True  # far from the image edges, where D is cut to 0


def Phi(x):
    return 0.5 * (1.0 + np.vectorize(math.erf)(np.asarray(x) / math.sqrt(2.0)))


def phi(x):
    return np.exp(-0.5 * np.asarray(x) ** 2) / math.sqrt(2.0 * math.pi)


def gain():
    # the peak of exp(-u) - exp(-9u) over u, found numerically here (not sbc's closed form)
    u = np.linspace(0.0, 2.0, 2_000_001)
    return 1.0 / np.max(np.exp(-u) - np.exp(-9.0 * u))


def grey_image(y):
    """Display values whose linearised luminance is y (H, W) on every channel."""
    v = np.clip(y, 0.0, 1.0) ** (1.0 / 2.2)
    return np.repeat(v[:, :, None], 3, axis=2)


def images_with_difference(d_row, y0=0.25):
    y_ref = np.full((H, W), y0)
    y = y_ref + np.broadcast_to(d_row, (H, W))
    return grey_image(y), grey_image(y_ref)


def sampled_dog_1d(row, s_c):
    """The DoG applied along x by hand: scipy's kernel is exp(-m^2 / (2 s^2)) sampled at
    integers |m| <= int(4 s + 0.5) and normalised to sum 1; zero outside the image."""

    def blur(s):
        r = int(4.0 * s + 0.5)
        m = np.arange(-r, r + 1)
        w = np.exp(-(m**2) / (2.0 * s * s))
        return np.convolve(row, w / w.sum(), mode="same")

    return gain() * (blur(s_c) - blur(3.0 * s_c))


@pytest.mark.parametrize("arcmin", [0.886, 1.77, 3.54])
def test_step_matches_hand_computed_contrast(arcmin):
    a, x0, y0 = 0.02, 120.0, 0.25  # luminance step of height a between columns 119 and 120
    d_row = np.where(COLS > x0, a, 0.0)
    rgb, ref = images_with_difference(d_row, y0)
    out = sbc.spurious_band_contrast(rgb, ref, INTERIOR, scales_arcmin=(arcmin,))
    s_c = arcmin / 60.0 * 60.0
    # D is constant in y, so the 2-D filter acts as the 1-D one along x
    sampled = np.abs(sampled_dog_1d(d_row, s_c)[INSET:-INSET]).max() / y0
    assert out["sbc_max"] == pytest.approx(sampled, rel=1e-9)
    assert out[f"sbc_max_{arcmin:g}"] == out["sbc_max"]
    # the continuous model: a (Phi(x / s_c) - Phi(x / s_s)) at the pixel centres, which the
    # sampled kernel matches to its midpoint-rule error, O(1 / s_c^2)
    x = COLS[INSET:-INSET] - x0
    continuous = gain() * a * np.abs(Phi(x / s_c) - Phi(x / (3.0 * s_c))).max() / y0
    assert out["sbc_max"] == pytest.approx(continuous, rel=0.04 / s_c**2)
    # its peak is at x* = 1.5 s_c sqrt(ln 3), about the same whatever the scale
    xs = 1.5 * math.sqrt(math.log(3.0))
    assert continuous == pytest.approx(gain() * a * (Phi(xs) - Phi(xs / 3)) / y0, rel=0.02)


def test_ramp_kink_matches_hand_computed_contrast():
    b, x0, y0 = 1e-3, 120.5, 0.3  # slope change b per px at the centre of column 120
    d_row = b * np.maximum(COLS - x0, 0.0)
    rgb, ref = images_with_difference(d_row, y0)
    out = sbc.spurious_band_contrast(rgb, ref, INTERIOR, scales_arcmin=(1.77,))
    sampled = np.abs(sampled_dog_1d(d_row, 1.77)[INSET:-INSET]).max() / y0
    assert out["sbc_max"] == pytest.approx(sampled, rel=1e-9)
    # continuous: G_s * max(x, 0) = x Phi(x/s) + s phi(x/s); the DoG's response peaks at the
    # kink, where it is b (s_c - s_s) / sqrt(2 pi) = -2 s_c b / sqrt(2 pi)
    assert out["sbc_max"] == pytest.approx(
        gain() * 2 * 1.77 * b / math.sqrt(2 * math.pi) / y0, rel=0.04 / 1.77**2
    )


def test_ppd_scales_the_filter():
    b, x0 = 1e-3, 120.5
    rgb, ref = images_with_difference(b * np.maximum(COLS - x0, 0.0))

    def kink(ppd, arcmin):
        return sbc.spurious_band_contrast(rgb, ref, INTERIOR, ppd=ppd, scales_arcmin=(arcmin,))

    assert sbc.sigma_px(1.77, 120) == 2 * sbc.sigma_px(1.77, 60) == pytest.approx(3.54)
    # doubling ppd doubles sigma_px: the same filter as doubling the angle ...
    assert kink(120, 1.77)["sbc_max"] == pytest.approx(kink(60, 3.54)["sbc_max"], rel=1e-12)
    # ... and the kink response is proportional to s_c (to the sampling error)
    assert kink(120, 1.77)["sbc_max"] / kink(60, 1.77)["sbc_max"] == pytest.approx(2.0, rel=0.01)


@pytest.mark.parametrize("shape", [(64, 80), (7, 300), (1, 1)])
def test_dog_filter_is_scipys_direct_blurs(shape):
    """The FFT filtering sums what scipy's direct, zero-padded, truncated blurs sum: the
    same kernels, no wrap-around (a surround wider than the image included)."""
    from scipy.ndimage import gaussian_filter

    d = np.random.default_rng(5).normal(size=shape)
    for s in (0.3, 0.886, 1.77, 7.08, 30.0):
        blurs = [gaussian_filter(d, w, mode="constant", cval=0.0, truncate=4.0) for w in (s, 3 * s)]
        direct = (blurs[0] - blurs[1]) * sbc.DOG_GAIN
        got = sbc.dog_filter(d, s)
        assert got.shape == shape and got.flags.c_contiguous
        assert np.abs(got - direct).max() <= 1e-14 * np.abs(d).max()


def test_dog_frequency_response_peaks_at_one():
    n, s_c = 512, sbc.sigma_px(sbc.PRIMARY_ARCMIN)
    delta = np.zeros((n, n))
    delta[n // 2, n // 2] = 1.0
    kernel = sbc.dog_filter(delta, s_c)
    assert abs(kernel.sum()) < 1e-12  # zero mean
    spectrum = np.abs(np.fft.fft2(kernel))
    assert spectrum.max() == pytest.approx(1.0, abs=2e-4)
    f = np.fft.fftfreq(n)
    fy, fx = np.meshgrid(f, f, indexing="ij")
    i = np.unravel_index(np.argmax(spectrum), spectrum.shape)
    # the peak sits at 4 cycles per degree for the primary scale at 60 pixels per degree
    assert np.hypot(fx[i], fy[i]) * 60 == pytest.approx(4.0, abs=60 / n)
    assert sbc.dog_peak_frequency(s_c) * 60 == pytest.approx(4.0, abs=2e-3)
    assert sbc.dog_response(sbc.dog_peak_frequency(s_c), s_c) == pytest.approx(1.0)


def test_identical_images_have_zero_sbc_and_band_map():
    rng = np.random.default_rng(1)
    ref = rng.uniform(0.2, 0.8, (H, W, 3))
    out = sbc.spurious_band_contrast(ref, ref, INTERIOR)
    assert out["sbc_max"] == 0.0 and out["sbc_p999"] == 0.0
    assert sbc.band_map(ref, ref).max() == 0.0


def test_differences_off_the_covered_pixels_are_ignored():
    a = 0.02
    rgb, ref = images_with_difference(np.where(COLS > 120.0, a, 0.0))
    covered = np.zeros((H, W), dtype=bool)  # nothing covered in both: D = 0
    assert sbc.spurious_band_contrast(rgb, ref, INTERIOR, covered=covered)["sbc_max"] == 0.0


def test_colour_luminance_uses_linearised_channels():
    rgb = np.zeros((1, 1, 3))
    rgb[0, 0] = (0.5, 1.0, 2.0)  # clamped to 1 for blue
    expected = 0.2126 * 0.5**2.2 + 0.7152 + 0.0722
    assert sbc.luminance(rgb)[0, 0] == pytest.approx(expected)


def test_bad_inputs_raise():
    ref = np.full((H, W, 3), 0.5)
    with pytest.raises(MeshlightError, match="differ in size"):
        sbc.spurious_band_contrast(ref[:-1], ref, INTERIOR)
    bad = ref.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(MeshlightError, match="NaN"):
        sbc.spurious_band_contrast(bad, ref, INTERIOR)
    with pytest.raises(MeshlightError, match="empty"):
        sbc.spurious_band_contrast(ref, ref, np.zeros((H, W), dtype=bool))
    with pytest.raises(MeshlightError, match="black"):
        sbc.spurious_band_contrast(ref, ref * 0.0, INTERIOR)
    with pytest.raises(MeshlightError, match="ppd"):
        sbc.spurious_band_contrast(ref, ref, INTERIOR, ppd=0.0)
    with pytest.raises(MeshlightError, match="boolean"):
        sbc.spurious_band_contrast(ref, ref, INTERIOR.astype(float))


def test_threaded_filters_are_the_filters_one_by_one():
    d = np.random.default_rng(3).normal(size=(64, 80))
    sigmas = [sbc.sigma_px(a) for a in sbc.SCALES_ARCMIN]
    for got, s in zip(sbc.dog_filters(d, sigmas), sigmas, strict=True):
        assert np.array_equal(got, sbc.dog_filter(d, s))  # bit for bit, in the given order
    # behind: one thread of their own from the function making d, the rest blurred by the
    # caller when it asks (here at once, so both share the blurs)
    for wait in (False, True):
        result = sbc.start_dog_filters(lambda: d.copy(), sigmas, behind=True)
        if wait:  # the thread has blurred everything once this is through its queue
            behind.pool().submit(lambda: None).result()
        for got, s in zip(result(), sigmas, strict=True):
            assert np.array_equal(got, sbc.dog_filter(d, s))
