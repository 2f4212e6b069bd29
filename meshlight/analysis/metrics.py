"""Image metrics of a mesh rendering against the exact reference (design/metrics.md).

All metrics work on float images before 8-bit quantisation. ``image`` arguments are either
objects with ``.rgb`` (H, W, 3) and ``.mask`` (H, W) coverage in [0, 1] (``Image``,
``ReferenceImage``) or plain (H, W, 3) arrays (then taken as fully covered). A pixel is
*covered* when its coverage is 1 (all its samples hit; to 1e-6): partly covered rim pixels
mix in the background and belong to the silhouette error, not to the shading metrics.

- Interior mask M (:func:`interior_mask`): covered in both images and the exact normal has
  n . v >= 0.3 at the pixel centre (v the unit vector to the eye).
- Shading error (:func:`shading_error`): |I_mesh - I_exact| over M, pooled over the three
  channels (and RMS per channel), in units of 1/255.
- Spurious band contrast: ``sbc.py``.
- Silhouette error (:func:`silhouette_error`, :func:`coverage_difference`): see there.
- Highlight error (:func:`highlight_error`): position and value of the brightest pixel.
- :func:`compare`: everything in one flat dict with the viewing condition.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import MeshlightError
from . import sbc
from .behind import later

COVERED = 1.0 - 1e-6  # coverage at or above which a pixel counts as covered
N_DOT_V_MIN = 0.3  # interior mask: exact n . v at least this
LEVELS = 255.0  # errors are reported in 1/255 units
PLATEAU = 1e-9  # highlight: values this close to the maximum tie with it


# ---------------------------------------------------------------------------------------------
# inputs


def _rgb(image, name: str) -> np.ndarray:
    rgb = getattr(image, "rgb", image)
    return sbc.as_image(rgb, name)


def _coverage(image, name: str, shape: tuple[int, int]) -> np.ndarray | None:
    """The image's coverage (H, W) float64, or None for a plain array."""
    mask = getattr(image, "mask", None)
    if mask is None:
        return None
    return _coverage_array(mask, name, shape)


def _coverage_array(mask, name: str, shape: tuple[int, int] | None = None) -> np.ndarray:
    m = np.asarray(mask, dtype=np.float64)
    if m.ndim != 2 or (shape is not None and m.shape != shape):
        want = f"{shape}" if shape is not None else "(H, W)"
        raise MeshlightError(f"{name} coverage mask has shape {m.shape}, expected {want}")
    if not np.isfinite(m).all():
        raise MeshlightError(f"{name} coverage mask contains NaN or infinite values")
    if m.size and (m.min() < 0.0 or m.max() > 1.0):
        raise MeshlightError(
            f"{name} coverage mask must lie in [0, 1], found [{m.min():g}, {m.max():g}]"
        )
    return m


def _pair(image, reference) -> tuple[np.ndarray, np.ndarray]:
    return sbc.as_image_pair(_rgb(image, "image"), _rgb(reference, "reference"))


def covered_in_both(image, reference) -> np.ndarray | None:
    """(H, W) bool: pixels fully covered in both images (None when neither has a mask)."""
    a, _ = _pair(image, reference)
    shape = a.shape[:2]
    return _covered(_coverage(image, "image", shape), _coverage(reference, "reference", shape))


def _covered(*coverages: np.ndarray | None) -> np.ndarray | None:
    """(H, W) bool: covered in every one of the coverages given (None when none is)."""
    masks = [m for m in coverages if m is not None]
    if not masks:
        return None
    out = masks[0] >= COVERED
    for m in masks[1:]:
        out &= m >= COVERED
    return out


def interior_mask(image, reference, n_dot_v_min: float = N_DOT_V_MIN) -> np.ndarray:
    """The interior mask M (H, W) bool: covered in both, exact n . v >= ``n_dot_v_min``.

    ``reference`` must carry ``n_dot_v`` (H, W): a ``ReferenceImage``, or an ``Image`` with
    ``extras["n_dot_v"]`` (``ReferenceImage.to_image()``).
    """
    a, _ = _pair(image, reference)
    n_dot_v = _n_dot_v(reference, a.shape[:2])
    return _interior_of(n_dot_v, covered_in_both(image, reference), n_dot_v_min)


def _n_dot_v(reference, shape: tuple[int, int]) -> np.ndarray:
    """The reference's exact n . v (H, W) float64, checked."""
    n_dot_v = getattr(reference, "n_dot_v", None)
    if n_dot_v is None:
        n_dot_v = getattr(reference, "extras", {}).get("n_dot_v")
    if n_dot_v is None:
        raise MeshlightError("interior_mask: the reference has no n_dot_v (use render_reference)")
    n_dot_v = np.asarray(n_dot_v, dtype=np.float64)
    if n_dot_v.shape != shape:
        raise MeshlightError(f"reference n_dot_v has shape {n_dot_v.shape}, images {shape}")
    if not np.isfinite(n_dot_v).all():
        raise MeshlightError("reference n_dot_v contains NaN or infinite values")
    return n_dot_v


def _interior_of(
    n_dot_v: np.ndarray, covered: np.ndarray | None, n_dot_v_min: float = N_DOT_V_MIN
) -> np.ndarray:
    interior = n_dot_v >= n_dot_v_min
    if covered is not None:
        interior &= covered
    return interior


@dataclass(frozen=True)
class ReferenceArrays:
    """What the metrics read of a reference image, checked and derived once (the rows of a
    study that share a reference share these too): ``rgb`` (H, W, 3) float64, ``coverage``
    (H, W) float64 (None for a plain array), the exact ``n_dot_v`` (H, W), and the
    ``luminance`` (``sbc.luminance``) and ``luma`` (the highlight's) (H, W) of ``rgb``."""

    rgb: np.ndarray
    coverage: np.ndarray | None
    n_dot_v: np.ndarray
    luminance: np.ndarray
    luma: np.ndarray

    @classmethod
    def of(cls, reference) -> ReferenceArrays:
        rgb = _rgb(reference, "reference")
        shape = rgb.shape[:2]
        return cls(
            rgb=rgb,
            coverage=_coverage(reference, "reference", shape),
            n_dot_v=_n_dot_v(reference, shape),
            luminance=sbc.luminance(rgb),
            luma=rgb @ np.asarray(sbc.LUMA),
        )


def _interior(interior, shape: tuple[int, int], what: str) -> np.ndarray:
    m = sbc.as_bool_mask(interior, shape, "interior")
    if m is None or not m.any():
        raise MeshlightError(
            f"{what}: the interior mask is empty (no pixel covered in both images with "
            f"n . v >= {N_DOT_V_MIN}); is the sphere in view and large enough?"
        )
    return m


# ---------------------------------------------------------------------------------------------
# shading error


def shading_error(image, reference, interior: np.ndarray) -> dict[str, float]:
    """Shading error over the interior mask, in units of 1/255.

    image, reference: (H, W, 3) float images or Image-likes; interior: (H, W) bool.
    Returns ``shading_rms``, ``shading_p99`` (99th percentile, linear interpolation) and
    ``shading_max`` of |I_mesh - I_exact| over all interior pixels and the three channels,
    and ``shading_rms_r`` / ``_g`` / ``_b`` per channel.
    """
    a, b = _pair(image, reference)
    return _shading_error(a, b, _interior(interior, a.shape[:2], "shading_error"))


def _shading_error(a: np.ndarray, b: np.ndarray, m: np.ndarray) -> dict[str, float]:
    err = np.abs(_pixels(a, m) - _pixels(b, m)) * LEVELS  # (k, 3)
    sq = np.square(err)
    out = {
        "shading_rms": float(np.sqrt(np.mean(sq))),
        "shading_p99": float(np.percentile(err, 99.0)),
        "shading_max": float(err.max()),
    }
    for ch, rms in zip("rgb", np.sqrt(np.mean(sq, axis=0)), strict=True):
        out[f"shading_rms_{ch}"] = float(rms)
    return out


def _pixels(rgb: np.ndarray, m: np.ndarray) -> np.ndarray:
    """rgb[m] (k, 3) of an (H, W, 3) image and an (H, W) mask: the same pixels in the same
    order, ten times faster than NumPy's boolean indexing with a trailing axis."""
    return np.compress(m.ravel(), rgb.reshape(-1, rgb.shape[-1]), axis=0)


# ---------------------------------------------------------------------------------------------
# spurious band contrast


def spurious_band_contrast(
    image, reference, interior: np.ndarray, ppd: float = sbc.DEFAULT_PPD
) -> dict[str, float]:
    """SBC (``sbc.spurious_band_contrast``) with D zero off the pixels covered in both."""
    a, b = _pair(image, reference)
    m = _interior(interior, a.shape[:2], "spurious_band_contrast")
    return sbc.spurious_band_contrast(a, b, m, covered=covered_in_both(image, reference), ppd=ppd)


def band_map(
    image, reference, ppd: float = sbc.DEFAULT_PPD, sigma_arcmin: float = sbc.PRIMARY_ARCMIN
) -> np.ndarray:
    """|K * D| (H, W) at one centre size (``sbc.band_map``), D zero off the covered pixels."""
    a, b = _pair(image, reference)
    return sbc.band_map(a, b, covered_in_both(image, reference), ppd, sigma_arcmin)


# ---------------------------------------------------------------------------------------------
# silhouette error


def silhouette_error(mask: np.ndarray, outline, samples: int = 1) -> dict[str, float]:
    """Silhouette error (px) of a rendered coverage ``mask`` (H, W) against the exact outline.

    ``outline`` is a ``SphereOutline`` (``ReferenceImage.outline``); ``samples`` the s of
    the s x s supersampling that produced ``mask``. c_e is the exact coverage of the same
    sample positions (pixel centres for s = 1) and Delta = mask - c_e per pixel; a pixel is
    misclassified where |Delta| >= 1 / (2 s^2) (a sample on the wrong side of the outline).

    - ``silhouette_max_px``: the max over misclassified pixels of the smallest shift of the
      true outline, taken as straight across the pixel (along its normal there), that gives
      the pixel its rendered coverage, i.e. the rendered edge's least distance from the true
      one. For s = 1 this is the distance d from the pixel centre to the outline (a centre
      covered but outside the outline, or uncovered but inside). For s > 1 the coverage
      fractions are compared: with q_1 >= ... >= q_{s^2} the samples' offsets from the pixel
      centre along the inward normal and k = mask * s^2 covered samples, the edge's signed
      offset lies in [-q_k, -q_{k+1}) and the error is the distance from the true signed
      offset (+-d, + inside) to that interval. 0 when no pixel is misclassified.
    - ``silhouette_mean_px``: sum |Delta| (the area, px^2, between the rendered and the true
      outline) divided by the length of the true outline inside the image (px): the mean
      normal displacement of the rendered outline, the measure of :func:`coverage_difference`.

    The exact disc gives 0 and 0. A disc shifted by one pixel gives a max of at most 1
    (exactly 1 where a sample lies on the shifted outline along the shift) and a mean of
    2 / pi (the mean of |cos| around the circle).
    """
    s = int(samples)
    if s < 1:
        raise MeshlightError(f"silhouette_error: samples must be >= 1, got {samples!r}")
    if outline is None:
        raise MeshlightError("silhouette_error: no outline (the eye is inside the sphere)")
    shape = (outline.camera.height, outline.camera.width)
    m = _coverage_array(mask, "rendered", shape)
    exact = outline.coverage(s)
    delta = np.abs(m - exact)
    length = outline.length_px
    if length <= 0.0:
        raise MeshlightError("silhouette_error: the sphere's outline is not inside the image")
    out = {"silhouette_mean_px": float(delta.sum()) / length, "silhouette_max_px": 0.0}
    rows, cols = np.nonzero(delta >= 0.5 / (s * s))
    if len(rows):
        x, y = cols + 0.5, rows + 0.5
        d, n_in = outline.closest(x, y)
        signed = np.where(outline.contains(x, y), d, -d)
        offsets = (np.arange(s) + 0.5) / s - 0.5
        grid = np.stack(np.meshgrid(offsets, offsets), axis=-1).reshape(-1, 2)  # (s^2, 2)
        q = -np.sort(-(n_in @ grid.T), axis=1)  # (k, s^2) descending
        q = np.pad(q, ((0, 0), (1, 1)), constant_values=(np.inf, -np.inf))
        k = np.rint(m[rows, cols] * s * s).astype(np.int64)
        lo = -np.take_along_axis(q, k[:, None], axis=1)[:, 0]
        hi = -np.take_along_axis(q, k[:, None] + 1, axis=1)[:, 0]
        e = np.maximum(0.0, np.maximum(lo - signed, signed - hi))
        out["silhouette_max_px"] = float(e.max())
    return out


def outline_length(mask: np.ndarray) -> float:
    """Estimated outline length (px) of a coverage mask (H, W): the isotropic total
    variation sum |grad c| of the coverage smoothed by a Gaussian of sigma 1 px (exact for
    straight edges; within about 1 % for outlines curved on a radius of 20 px or more)."""
    from scipy.ndimage import gaussian_filter

    c = gaussian_filter(_coverage_array(mask, "mask"), 1.0, mode="constant", cval=0.0)
    gy, gx = np.gradient(c)
    return float(np.hypot(gx, gy).sum())


def coverage_difference(
    mask: np.ndarray, mask_fine: np.ndarray, outline_length_px: float | None = None
) -> dict[str, float]:
    """Silhouette error (px) of a mesh without an analytic surface, against its finest version.

    mask, mask_fine: (H, W) coverage in [0, 1] of the mesh and of the same mesh rendered
    from its finest available version. ``silhouette_mean_px`` = sum |mask - mask_fine|
    (the symmetric difference of the coverages, px^2) divided by the outline length
    (``outline_length_px``, default :func:`outline_length` of ``mask_fine``).
    """
    a = _coverage_array(mask, "mask")
    b = _coverage_array(mask_fine, "mask_fine", a.shape)
    length = outline_length(b) if outline_length_px is None else float(outline_length_px)
    if not (np.isfinite(length) and length > 0.0):
        raise MeshlightError(
            f"coverage_difference: the outline length must be positive, got {length!r} "
            "(is the finest mesh in view?)"
        )
    area = float(np.abs(a - b).sum())
    return {
        "silhouette_mean_px": area / length,
        "symmetric_difference_px2": area,
        "outline_length_px": length,
    }


# ---------------------------------------------------------------------------------------------
# highlight error


def _peak(values: np.ndarray, interior: np.ndarray) -> tuple[np.ndarray, float]:
    """Sub-pixel position (x, y) (px) and value of the maximum of values (H, W) over interior.

    A single brightest pixel is refined by a parabola through it and its row and column
    neighbours; a plateau (several connected pixels within ``PLATEAU`` of the maximum: a
    flat-shaded face, an 8-bit image) gives the centroid of its pixel centres.
    """
    from scipy.ndimage import label

    v = np.where(interior, values, -np.inf)
    r, c = np.unravel_index(int(np.argmax(v)), v.shape)
    top = float(v[r, c])
    labels, _ = label(v >= top - PLATEAU)
    rows, cols = np.nonzero(labels == labels[r, c])
    if len(rows) > 1:
        return np.array([cols.mean() + 0.5, rows.mean() + 0.5]), top
    pos = np.array([c + 0.5, r + 0.5])
    for axis, (lo, hi) in enumerate((((r, c - 1), (r, c + 1)), ((r - 1, c), (r + 1, c)))):
        inside = all(0 <= i < n for p in (lo, hi) for i, n in zip(p, v.shape, strict=True))
        if inside and np.isfinite(v[lo]) and np.isfinite(v[hi]):
            curv = v[lo] - 2.0 * top + v[hi]
            if curv < 0.0:  # a parabola through the three values
                pos[axis] += float(np.clip(0.5 * (v[lo] - v[hi]) / curv, -0.5, 0.5))
    return pos, top


def highlight_error(image, reference, interior: np.ndarray) -> dict[str, float]:
    """Where and how bright the highlight is, mesh against exact.

    The highlight is the maximum over the interior mask of the luma 0.2126 R + 0.7152 G +
    0.0722 B of the (display, not linearised) values, located to sub-pixel precision by a
    parabola through it and its row and column neighbours, or at the centroid of a plateau
    of tied pixels. Returns
    ``highlight_position_px`` (distance between the two peaks, px) and
    ``highlight_value_diff`` (peak of the mesh image minus peak of the exact one, 1/255).
    """
    a, b = _pair(image, reference)
    m = _interior(interior, a.shape[:2], "highlight_error")
    luma = np.asarray(sbc.LUMA)
    return _highlight_error(a @ luma, b @ luma, m)


def _highlight_error(luma: np.ndarray, luma_ref: np.ndarray, m: np.ndarray) -> dict[str, float]:
    pos_a, val_a = _peak(luma, m)
    pos_b, val_b = _peak(luma_ref, m)
    return {
        "highlight_position_px": float(np.linalg.norm(pos_a - pos_b)),
        "highlight_value_diff": (val_a - val_b) * LEVELS,
    }


# ---------------------------------------------------------------------------------------------
# everything


def compare(image, reference, scene, ppd: float = sbc.DEFAULT_PPD) -> dict[str, float]:
    """All metrics of :func:`compare_with_band_map`, without the map."""
    return compare_with_band_map(image, reference, scene, ppd)[0]


def compare_with_band_map(
    image,
    reference,
    scene,
    ppd: float = sbc.DEFAULT_PPD,
    silhouette=None,
    arrays: ReferenceArrays | None = None,
) -> tuple[dict[str, float], np.ndarray]:
    """(metrics, band map): the band map is the contrast |K * D| / mean(Y_exact over M)
    (H, W) at the primary centre size (:func:`band_map` over that mean), taken from the SBC's
    own filtering (a study row shows it beside its image: filtered once). ``silhouette``:
    a stand-in for :func:`silhouette_error` with its arguments and result (a study's rows
    keep its value for a coverage mask they have seen). ``arrays``: the reference's
    ``ReferenceArrays.of(reference)``, when the caller keeps them (default: made here).

    All metrics of a rendered ``image`` against ``render_reference(scene)``, one flat dict.

    Keys: the viewing condition (``width``, ``height``, ``samples``, ``ppd``,
    ``radius_px``: on-screen radius of the sphere, or of a surface's bounding sphere),
    ``interior_px`` (size of M), then those of :func:`shading_error`,
    :func:`spurious_band_contrast`, :func:`silhouette_error` and :func:`highlight_error`.
    A surface's outline (``SurfaceOutline``) adds ``outline_px`` (the length of the
    coverage's edge: the outer rim and, seen through a torus's hole, its inner rim, which
    the silhouette error measures) and ``inner_contour_px`` (the visible contours inside
    the coverage, where the surface passes in front of itself: coverage does not change
    there, so the silhouette error cannot see them; the shading error does). A Loop limit
    reference (``render_limit_reference``: no outline, an ``accuracy``) is measured by
    :func:`coverage_difference` against its coverage (``silhouette_max_px`` and
    ``radius_px`` NaN; ``outline_px`` the estimated outline length), and so is the exact
    reference of a scene of objects (``ReferenceImage.objects``: they hide each other).
    """
    return start_compare(image, reference, scene, ppd, silhouette, arrays)()


def start_compare(
    image,
    reference,
    scene,
    ppd: float = sbc.DEFAULT_PPD,
    silhouette=None,
    arrays: ReferenceArrays | None = None,
    behind: bool = False,
) -> Callable[[], tuple[dict[str, float], np.ndarray]]:
    """:func:`compare_with_band_map` begun: its inputs checked (bad ones raise here) and its
    filterings started; the function returned measures the rest and gives (metrics, band
    map). ``behind``: the luminance, the filterings, the band contrasts, the shading error
    and the others queued on a thread of their own (``behind.later``), so the caller may work
    on before it asks for the result (a study row renders its other timed repeats
    meanwhile); what that thread has not begun by then, the caller computes."""
    mask = getattr(image, "mask", None)
    if mask is None:
        raise MeshlightError("compare: the image needs a coverage mask (an Image)")
    outline = getattr(reference, "outline", None)
    world = bool(getattr(reference, "objects", ()))  # objects hide each other: no one outline
    limit = outline is None and (getattr(reference, "accuracy", None) is not None or world)
    if outline is None and not limit:
        raise MeshlightError(
            "compare: the reference has no outline (use render_reference on a sphere scene "
            "with the eye outside the sphere)"
        )
    a = _rgb(image, "image")
    ref = ReferenceArrays.of(reference) if arrays is None else arrays
    sbc.check_same_size(a, ref.rgb)
    covered = _covered(_coverage(image, "image", a.shape[:2]), ref.coverage)
    interior = _interior_of(ref.n_dot_v, covered)
    out: dict[str, float] = {
        "width": int(scene.image.width),
        "height": int(scene.image.height),
        "samples": int(scene.image.samples),
        "ppd": float(sbc.as_positive(ppd, "ppd")),
        "radius_px": float(outline.radius_px) if outline is not None else float("nan"),
        "interior_px": int(interior.sum()),
    }
    m = _interior(interior, a.shape[:2], "shading_error")
    # the filterings run in their threads while this one measures the rest
    y = (lambda: sbc.luminance(a)) if behind else sbc.luminance(a)
    bands = sbc.start_band_contrasts(y, ref.luminance, m, covered, ppd, behind=behind)

    def others() -> dict[str, float]:
        """The silhouette and highlight errors (and a surface's outline lengths)."""
        rest: dict[str, float] = {}
        if limit:
            sil = coverage_difference(mask, reference.mask)
            rest.update(
                silhouette_mean_px=sil["silhouette_mean_px"], silhouette_max_px=float("nan")
            )
            rest["outline_px"] = sil["outline_length_px"]
        else:
            rest.update((silhouette or silhouette_error)(mask, outline, scene.image.samples))
        if hasattr(outline, "interior"):
            rest["outline_px"] = float(outline.length_px)
            rest["inner_contour_px"] = float(outline.interior.length_px)
        rest.update(_highlight_error(a @ np.asarray(sbc.LUMA), ref.luma, m))
        return rest

    def shading() -> dict[str, float]:
        return _shading_error(a, ref.rgb, m)

    if behind:
        shading, others = later(shading), later(others)

    def result() -> tuple[dict[str, float], np.ndarray]:
        shaded, rest = shading(), others()
        sbc_values, maps = bands()
        return {**out, **shaded, **sbc_values, **rest}, maps[sbc.PRIMARY_ARCMIN]

    return result
