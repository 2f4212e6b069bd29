"""Spurious band contrast (SBC): the Mach bands a tessellation adds (design/metrics.md).

Lateral inhibition turns a kink or step in the brightness profile into a visible bright or
dark band. SBC filters the luminance difference between the mesh image and the exact image
with a centre-surround (difference of Gaussians) filter sized in visual angle:

1. Y = clamp(v, 0, 1)^2.2 per channel, luminance 0.2126 R + 0.7152 G + 0.0722 B of the
   linearised channels (:func:`luminance`).
2. D = Y_mesh - Y_exact on pixels covered in both images, 0 elsewhere.
3. K = c (G(s_c) - G(s_s)), s_s = 3 s_c, G unit-integral 2-D Gaussians, so K sums to zero.
4. SBC = max over the interior mask M of |K * D| / mean(Y_exact over M), per centre size and
   the max over sizes; also the 99.9th percentile (linear interpolation) over M.

The normalisation c, worked out analytically: a unit-integral 2-D Gaussian of standard
deviation s has the radial frequency response exp(-2 pi^2 s^2 f^2) (f in cycles per pixel).
With u = 2 pi^2 s_c^2 f^2 the DoG's response is H(u) = exp(-u) - exp(-9 u); dH/du = 0 at
exp(8 u) = 9, i.e. u* = ln(9) / 8 = ln(3) / 4, so the peak is at

    f* = sqrt(ln 3 / (8 pi^2)) / s_c = 0.11796 / s_c   (4.0 cycles/degree for s_c = 1.77')

with height H* = 9^(-1/8) - 9^(-9/8) = (8/9) 3^(-1/4) = 0.67544, and c = 1 / H*.

Filtering is that of ``scipy.ndimage.gaussian_filter`` with ``mode="constant"`` (cval 0: D
is 0 outside the image, as it is on the background) and ``truncate=4.0`` (kernel radius
int(4 sigma + 0.5); the truncated kernel is renormalised, so K still sums to zero), done as
one product of spectra per size (:func:`dog_filter`).
Sizes: sigma_px = sigma_arcmin / 60 * ppd, ppd = pixels per degree of visual angle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cache, lru_cache

import numpy as np

from ..errors import MeshlightError
from ..renderer.tuning import available_cores
from .behind import later

SCALES_ARCMIN = (0.886, 1.77, 3.54, 7.08)  # centre sigma of each DoG, arc minutes
PRIMARY_ARCMIN = 1.77  # peak response at 4 cycles/degree
SURROUND_RATIO = 3.0  # s_s / s_c
DEFAULT_PPD = 60.0  # a 24-inch 1080p screen seen from 95 cm: one pixel per arc minute
GAMMA = 2.2
LUMA = (0.2126, 0.7152, 0.0722)  # Rec. 709 weights of the linearised channels
TRUNCATE = 4.0  # gaussian_filter kernel radius in sigmas

# analytic peak of exp(-u) - exp(-9 u) (see the module docstring)
_U_PEAK = math.log(3.0) / 4.0
DOG_PEAK_RESPONSE = (8.0 / 9.0) * 3.0**-0.25
DOG_GAIN = 1.0 / DOG_PEAK_RESPONSE


def sigma_px(sigma_arcmin: float, ppd: float = DEFAULT_PPD) -> float:
    """A visual angle in arc minutes -> pixels at ``ppd`` pixels per degree."""
    ppd = as_positive(ppd, "ppd")
    return as_positive(sigma_arcmin, "sigma_arcmin") / 60.0 * ppd


def dog_peak_frequency(sigma_c_px: float) -> float:
    """Radial frequency (cycles per pixel) where the DoG of centre ``sigma_c_px`` peaks."""
    return math.sqrt(_U_PEAK / (2.0 * math.pi**2)) / as_positive(sigma_c_px, "sigma_c_px")


def dog_response(f: np.ndarray, sigma_c_px: float) -> np.ndarray:
    """The normalised DoG's radial frequency response at ``f`` (cycles per pixel); peak 1."""
    u = 2.0 * math.pi**2 * sigma_c_px**2 * np.asarray(f, dtype=np.float64) ** 2
    return DOG_GAIN * (np.exp(-u) - np.exp(-(SURROUND_RATIO**2) * u))


def dog_filter(d: np.ndarray, sigma_c_px: float) -> np.ndarray:
    """K * d (H, W) for the normalised DoG of centre ``sigma_c_px`` pixels; d (H, W) float64.

    The same sum as ``scipy.ndimage.gaussian_filter(d, s, mode="constant", cval=0.0,
    truncate=4.0)`` of the centre minus that of the surround, times ``DOG_GAIN`` (the same
    truncated, renormalised kernels, zero outside the image), computed by FFT: the image
    padded with zeros by the surround's radius (so no wrap-around reaches it), one forward
    transform, a product with the DoG's transfer function, one inverse. The surround of the
    widest default size has 171 taps, and the eight direct blurs of the four sizes were
    about 55 ms of a 256 x 256 study row; the transforms take a few. The rounding differs
    from the direct sums: within 1e-14 of max |d| (tests/analysis/test_sbc.py)."""
    s = as_positive(sigma_c_px, "sigma_c_px")
    d = np.asarray(d, dtype=np.float64)
    if d.ndim != 2:
        raise MeshlightError(f"dog_filter: d must be an (H, W) array, got shape {d.shape}")
    from scipy import fft

    h, w = d.shape
    reach = _radius(SURROUND_RATIO * s)
    shape = (fft.next_fast_len(h + reach), fft.next_fast_len(w + reach, real=True))
    spectrum = fft.rfft2(d, s=shape)
    spectrum *= _transfer(shape, s)
    return np.ascontiguousarray(fft.irfft2(spectrum, s=shape)[:h, :w])


def _radius(sigma: float) -> int:
    """The kernel radius of ``gaussian_filter(..., truncate=TRUNCATE)`` for ``sigma``."""
    return int(TRUNCATE * sigma + 0.5)


def _kernel_spectrum(n: int, sigma: float, real: bool) -> np.ndarray:
    """The DFT (length n, or n // 2 + 1 if ``real``) of scipy's truncated, renormalised
    Gaussian of ``sigma`` centred on index 0 (negative offsets wrapped to the end): real,
    since the kernel is symmetric."""
    from scipy import fft

    r = _radius(sigma)
    x = np.arange(-r, r + 1)
    k = np.exp(-0.5 / sigma**2 * x.astype(np.float64) ** 2)
    k /= k.sum()
    wrapped = np.zeros(n)
    wrapped[x % n] = k
    return (fft.rfft(wrapped) if real else fft.fft(wrapped)).real


@lru_cache(maxsize=32)
def _transfer(shape: tuple[int, int], sigma_c: float) -> np.ndarray:
    """The normalised DoG's transfer function (ny, nx // 2 + 1) on an FFT grid of ``shape``
    (read-only: shared by every image of that size)."""
    ny, nx = shape
    surround = SURROUND_RATIO * sigma_c
    t = np.multiply.outer(_kernel_spectrum(ny, sigma_c, False), _kernel_spectrum(nx, sigma_c, True))
    t -= np.multiply.outer(
        _kernel_spectrum(ny, surround, False), _kernel_spectrum(nx, surround, True)
    )
    t *= DOG_GAIN
    t.flags.writeable = False
    return t


#: threads that filter the centre sizes of one image side by side (a study's local worker
#: counts only its share of the cores: beside other workers, threads only cost)
FILTER_THREADS = min(4, available_cores())


def dog_filters(d: np.ndarray, sigmas_px: list[float]) -> list[np.ndarray]:
    """[:func:`dog_filter` (d, s) for s in sigmas_px], the filterings in up to ``FILTER_THREADS``
    threads (:func:`start_dog_filters`). Bit for bit the filterings one by one."""
    return start_dog_filters(d, sigmas_px)()


def start_dog_filters(
    d: np.ndarray | Callable[[], np.ndarray], sigmas_px: list[float], behind: bool = False
) -> Callable[[], list[np.ndarray]]:
    """Start :func:`dog_filters` in up to ``FILTER_THREADS`` threads and return the function
    that waits for its result, so the caller works on meanwhile (scipy's FFTs release the
    GIL). Each size is a task. With one thread the filterings run in the returned function.

    ``behind``: the filterings in one thread of their own (``behind.later``), in the given
    order, and ``d`` may be the function that makes it (called there first), so a caller
    that keeps one core busy (a study row rendering its timed repeats) leaves them the
    other; the returned function filters itself, last size first, those that thread has
    not begun."""
    sigmas = [as_positive(s, "sigma_c_px") for s in sigmas_px]
    if behind:
        made = later(lambda: np.asarray(d() if callable(d) else d, dtype=np.float64))
        queued = [later(lambda s=s: dog_filter(made(), s)) for s in sigmas]
        return lambda: [q() for q in reversed(queued)][::-1]
    d = np.asarray(d, dtype=np.float64)
    if FILTER_THREADS <= 1 or len(sigmas) <= 1:
        return lambda: [dog_filter(d, s) for s in sigmas]
    futures = [_filter_pool().submit(dog_filter, d, s) for s in sigmas]
    return lambda: [f.result() for f in futures]


@cache
def _filter_pool() -> ThreadPoolExecutor:
    """The threads of ``dog_filters``, started once: starting threads for every image took
    longer than a filtering on a busy machine (a new thread waits to be scheduled)."""
    return ThreadPoolExecutor(FILTER_THREADS, thread_name_prefix="meshlight-dog")


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Relative luminance (H, W) of display values rgb (H, W, 3): sum_k w_k clamp(v_k)^2.2."""
    lin = np.clip(rgb, 0.0, 1.0) ** GAMMA
    return lin @ np.asarray(LUMA)


def band_map(
    rgb: np.ndarray,
    rgb_ref: np.ndarray,
    covered: np.ndarray | None = None,
    ppd: float = DEFAULT_PPD,
    sigma_arcmin: float = PRIMARY_ARCMIN,
) -> np.ndarray:
    """|K * D| (H, W) in luminance units: the bands the mesh adds, at one centre size.

    rgb, rgb_ref: (H, W, 3) float images (mesh, exact); covered: (H, W) bool, pixels covered
    in both (None: all). Divide by the mean exact luminance to read it as contrast.
    """
    rgb, rgb_ref = as_image_pair(rgb, rgb_ref)
    covered = as_bool_mask(covered, rgb.shape[:2], "covered")
    d = luminance(rgb) - luminance(rgb_ref)
    if covered is not None:
        d[~covered] = 0.0
    return np.abs(dog_filter(d, sigma_px(sigma_arcmin, ppd)))


def spurious_band_contrast(
    rgb: np.ndarray,
    rgb_ref: np.ndarray,
    interior: np.ndarray,
    covered: np.ndarray | None = None,
    ppd: float = DEFAULT_PPD,
    scales_arcmin: tuple[float, ...] = SCALES_ARCMIN,
) -> dict[str, float]:
    """SBC of a mesh image against the exact image (fractions, 0.01 = 1 %).

    rgb, rgb_ref: (H, W, 3) float images (mesh, exact); interior: (H, W) bool mask M;
    covered: (H, W) bool, pixels covered in both images (None: all); ppd: pixels per degree.
    Returns ``sbc_max`` and ``sbc_p999`` (max over scales of max / 99.9th percentile of
    |K * D| over M, divided by mean(Y_exact over M)), ``sbc_scale_arcmin`` (the scale giving
    ``sbc_max``) and per scale ``sbc_max_<arcmin>`` and ``sbc_p999_<arcmin>``
    (e.g. ``sbc_max_1.77``).
    """
    rgb, rgb_ref = as_image_pair(rgb, rgb_ref)
    shape = rgb.shape[:2]
    interior = as_bool_mask(interior, shape, "interior")
    covered = as_bool_mask(covered, shape, "covered")
    out, _ = band_contrasts(
        luminance(rgb), luminance(rgb_ref), interior, covered, ppd, scales_arcmin
    )
    return out


def band_contrasts(
    y: np.ndarray,
    y_ref: np.ndarray,
    interior: np.ndarray,
    covered: np.ndarray | None,
    ppd: float = DEFAULT_PPD,
    scales_arcmin: tuple[float, ...] = SCALES_ARCMIN,
) -> tuple[dict[str, float], dict[float, np.ndarray]]:
    """:func:`spurious_band_contrast` from luminances (H, W) already computed (mesh, exact;
    :func:`luminance`) and checked masks. Returns (its dict, the contrast map
    |K * D| / mean(Y_exact over M) (H, W) per scale, keyed by the scale in arc minutes), so
    a caller that also shows the band map filters once."""
    return start_band_contrasts(y, y_ref, interior, covered, ppd, scales_arcmin)()


def start_band_contrasts(
    y: np.ndarray | Callable[[], np.ndarray],
    y_ref: np.ndarray,
    interior: np.ndarray,
    covered: np.ndarray | None,
    ppd: float = DEFAULT_PPD,
    scales_arcmin: tuple[float, ...] = SCALES_ARCMIN,
    behind: bool = False,
) -> Callable[[], tuple[dict[str, float], dict[float, np.ndarray]]]:
    """:func:`band_contrasts` with its filterings started (:func:`start_dog_filters`): the
    function returned waits for them and gives the result. Bad inputs raise here.
    ``behind``: filtered in a thread of their own (``start_dog_filters``), and ``y`` may be
    the function that makes the luminance (called in that thread, with D)."""
    if not interior.any():
        raise MeshlightError("spurious_band_contrast: the interior mask is empty")
    mean_ref = float(y_ref[interior].mean())
    if mean_ref <= 0.0:
        raise MeshlightError(
            "spurious_band_contrast: the exact image is black on the interior mask; "
            "SBC (contrast relative to the mean luminance) is undefined there"
        )
    if not scales_arcmin:
        raise MeshlightError("spurious_band_contrast: scales_arcmin is empty")

    def difference() -> np.ndarray:
        d = (y() if callable(y) else y) - y_ref
        if covered is not None:
            d[~covered] = 0.0
        return d

    sigmas = [sigma_px(arcmin, ppd) for arcmin in scales_arcmin]
    filtered = start_dog_filters(difference if behind else difference(), sigmas, behind)

    def result() -> tuple[dict[str, float], dict[float, np.ndarray]]:
        out: dict[str, float] = {}
        maps: dict[float, np.ndarray] = {}
        peaks, p999s = [], []
        for arcmin, full in zip(scales_arcmin, filtered(), strict=True):
            full = np.abs(full, out=full)
            band = full[interior]
            peaks.append(float(band.max()) / mean_ref)
            p999s.append(float(np.percentile(band, 99.9)) / mean_ref)
            out[f"sbc_max_{arcmin:g}"] = peaks[-1]
            out[f"sbc_p999_{arcmin:g}"] = p999s[-1]
            full /= mean_ref
            maps[float(arcmin)] = full
        i = int(np.argmax(peaks))
        out["sbc_max"] = peaks[i]
        out["sbc_p999"] = max(p999s)
        out["sbc_scale_arcmin"] = float(scales_arcmin[i])
        return out, maps

    return later(result) if behind else result


# ---------------------------------------------------------------------------------------------
# validation (shared with metrics.py): checked float64 arrays or a MeshlightError naming them


def as_positive(x: float, name: str) -> float:
    x = float(x)
    if not (math.isfinite(x) and x > 0.0):
        raise MeshlightError(f"{name} must be a positive finite number, got {x!r}")
    return x


def as_image(x: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 3:
        raise MeshlightError(f"{name} must be an (H, W, 3) RGB image, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise MeshlightError(f"{name} contains NaN or infinite values")
    return a


def as_image_pair(rgb: np.ndarray, rgb_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = as_image(rgb, "image")
    b = as_image(rgb_ref, "reference")
    check_same_size(a, b)
    return a, b


def check_same_size(a: np.ndarray, b: np.ndarray) -> None:
    """Raise unless the image ``a`` and the reference ``b`` (H, W, 3) have one size."""
    if a.shape != b.shape:
        raise MeshlightError(
            f"image and reference differ in size: {a.shape[:2]} vs {b.shape[:2]} (H, W); "
            "render both with the same [image] width and height"
        )


def as_bool_mask(m: np.ndarray | None, shape: tuple[int, int], name: str) -> np.ndarray | None:
    if m is None:
        return None
    a = np.asarray(m)
    if a.shape != shape:
        raise MeshlightError(f"{name} mask has shape {a.shape}, the images are {shape}")
    if a.dtype != bool:
        raise MeshlightError(f"{name} mask must be boolean, got dtype {a.dtype}")
    return a
