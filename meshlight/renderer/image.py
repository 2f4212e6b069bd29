"""A rendered image: colours, coverage and how long each stage took; PNG and .npy files.

Files (the format comes from the extension):
- ``.png``: RGB, each channel floor(v * 255 + 0.5) of v clamped to [0, 1] (8 bits, through
  Pillow), or floor(v * 65535 + 0.5) with ``bits=16``; row 0 is the top. ``alpha=True``
  writes RGBA: alpha is the coverage (``mask``) and the colour that of the covered samples
  alone (straight alpha, as PNG means it: the background taken back out, (rgb - (1 - a)
  background) / a, and 0 where nothing is drawn), so the image composites over any
  background. Loading a PNG gives the colour over black (rgb a) and mask = alpha (1
  without alpha); Pillow reads a 16-bit PNG at 8 bits.
- ``.npy``: the float64 stack (H, W, 4) of rgb and mask, lossless (``alpha`` and ``bits``
  do not apply: it keeps both exactly).
Both are written atomically (``meshlight.files.atomic_write``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import numpy as np

from ..errors import MeshlightError
from ..files import atomic_write, atomic_write_bytes, read_bytes

FORMATS = (".png", ".npy")
BITS = (8, 16)


def image_format(path: str | os.PathLike) -> str:
    """The file format (".png" or ".npy") of path, or a MeshlightError naming it."""
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise MeshlightError(
            f"{path}: unknown image format {ext or '(no extension)'!r}; use one of "
            + ", ".join(FORMATS)
        )
    return ext


def to_uint8(rgb: np.ndarray) -> np.ndarray:
    """Float colours in [0, 1] -> uint8, floor(v * 255 + 0.5) after clamping."""
    return _quantised(rgb, 255.0, np.uint8)


def to_uint16(rgb: np.ndarray) -> np.ndarray:
    """Float colours in [0, 1] -> uint16, floor(v * 65535 + 0.5) after clamping."""
    return _quantised(rgb, 65535.0, np.uint16)


_QUANTISE_BLOCK = 1 << 15  # values per block of ``_quantised``: its temporary stays in cache


def _quantised(values, top: float, dtype) -> np.ndarray:
    """floor(v * top + 0.5) of ``values`` (any shape, any strides) clamped to [0, 1], as
    ``dtype``, computed in the values' float dtype as clip(v * top + 0.5, 0.5, top + 0.5)
    cast toward zero: the same numbers (in [0, 1] the same operations; below 0 and above 1
    both give an end, as v * top + 0.5 rounds monotonically), and the cast of a value of at
    least 0.5 is its floor, so the clamp writes the integers out itself.

    Channels (a last axis of at most 4) are taken one at a time, so each loop runs along a
    long axis (NumPy's inner loop over a last axis of 3 ran three values at a time), in
    blocks of the next axis through one small temporary, with no float copy of the image:
    a 2048 x 2048 image's rgb (a view of its rgb and mask) took 32 instead of 80-86 ms
    (clip, scale, offset, floor, astype: four float64 temporaries of its size)."""
    v = np.asarray(values)
    if v.dtype.kind != "f":
        v = v.astype(np.float64)
    out = np.empty(v.shape, dtype)
    if out.size == 0:
        return out
    if v.ndim >= 2 and v.shape[-1] <= 4:  # (channel, rows, ...) views
        src, dst = np.moveaxis(v, -1, 0), np.moveaxis(out, -1, 0)
    else:  # one "channel" (a single value as one row of one)
        src, dst = (v[None], out[None]) if v.ndim else (v.reshape(1, 1), out.reshape(1, 1))
    step = max(1, _QUANTISE_BLOCK * src.shape[1] // src.size)
    tmp = np.empty((src.shape[0], min(step, src.shape[1]), *src.shape[2:]), v.dtype)
    with np.errstate(over="ignore"):  # (v * top of a huge v is inf: clamped all the same)
        for s0 in range(0, src.shape[1], step):
            block = src[:, s0 : s0 + step]
            t = tmp[:, : block.shape[1]]
            np.multiply(block, top, out=t)
            t += 0.5
            np.clip(t, 0.5, top + 0.5, out=dst[:, s0 : s0 + step], casting="unsafe")
    return out


@dataclass(eq=False)
class Image:
    """``rgb`` (H, W, 3) float64 in [0, 1] (the background where nothing is drawn),
    ``mask`` (H, W) float64 coverage in [0, 1] (the fraction of covered samples),
    ``timings`` seconds per stage ("build", "normals", "rasterize", "shade"),
    ``extras``: further named per-pixel arrays a renderer may attach (the AOVs asked for:
    ``meshlight.renderer.aovs``), and ``background`` (3,) the colour rgb was composited over
    (black unless the renderer says). ``render`` returns rgb and mask as views of the
    renderer's pooled buffers (``context.Renderer``): they are the caller's to keep or
    change, and their memory is recycled only once nothing refers to them; they may be
    views of one (H, W, 4) array (rgb then coverage), so neither need be contiguous."""

    rgb: np.ndarray
    mask: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        rgb, mask = np.asarray(self.rgb), np.asarray(self.mask)  # (arrays as they are)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or mask.shape != rgb.shape[:2]:
            raise MeshlightError(
                f"Image: rgb must have shape (H, W, 3) and mask (H, W), got {rgb.shape} and "
                f"{mask.shape}"
            )
        self.rgb, self.mask = rgb, mask

    @property
    def width(self) -> int:
        """W, the image width in pixels."""
        return self.rgb.shape[1]

    @property
    def height(self) -> int:
        """H, the image height in pixels."""
        return self.rgb.shape[0]

    def straight_colour(self) -> np.ndarray:
        """(H, W, 3) the colour of each pixel's covered samples alone, in [0, 1]:
        (rgb - (1 - mask) background) / mask, 0 where the mask is 0 (see the module doc)."""
        a = self.mask[..., None]
        bg = np.asarray(self.background, dtype=np.float64)
        covered = a > 0
        out = np.divide(self.rgb - (1.0 - a) * bg, a, out=np.zeros_like(self.rgb), where=covered)
        return np.clip(out, 0.0, 1.0, out=out)

    def save(self, path: str | os.PathLike, alpha: bool = False, bits: int = 8) -> Path:
        """Write the image (format from the extension, atomically); returns the path.

        alpha: PNG with the coverage as alpha (RGBA, straight colour); bits: 8 or 16 bits a
        PNG channel. A .npy file keeps colours and mask exactly: alpha and bits are refused
        there (MeshlightError), as is any other bits."""
        p = Path(path)
        ext = image_format(p)
        if bits not in BITS:
            raise MeshlightError(f"{p}: a PNG has 8 or 16 bits a channel, not {bits!r}")
        if ext == ".npy":
            if alpha or bits != 8:
                raise MeshlightError(
                    f"{p}: a .npy image holds float64 colours and the mask already; alpha and "
                    "16 bits are PNG options"
                )
            stack = np.concatenate([self.rgb, self.mask[..., None]], axis=-1)
            stack = stack.astype(np.float64)

            def write(tmp):
                with open(tmp, "wb") as fh:
                    np.save(fh, stack)

            atomic_write(p, write)
            return p
        if alpha:
            channels = np.concatenate([self.straight_colour(), self.mask[..., None]], axis=-1)
        else:
            channels = self.rgb
        if bits == 16:
            from .png import encode_png

            return atomic_write_bytes(p, encode_png(to_uint16(channels)))
        from PIL import Image as PILImage

        pil = PILImage.fromarray(to_uint8(channels), mode="RGBA" if alpha else "RGB")
        atomic_write(p, lambda tmp: pil.save(tmp, format="PNG"))
        return p

    @classmethod
    def load(cls, path: str | os.PathLike) -> Image:
        """Read an image written by ``save`` (PNG: rgb = colour x alpha / 255, mask = alpha,
        1 without alpha; see the module docstring)."""
        p = Path(path)
        ext = image_format(p)
        if not p.is_file():
            raise MeshlightError(f"{p}: image file not found")
        data = read_bytes(p, "image file")
        try:  # (Pillow and NumPy raise OSError, ValueError and more for a bad file)
            if ext == ".png":
                return cls._from_png(data)
            stack = np.load(BytesIO(data), allow_pickle=False)
        except Exception as exc:
            from PIL import UnidentifiedImageError

            why = "not a PNG file" if isinstance(exc, UnidentifiedImageError) else exc
            raise MeshlightError(
                f"{p}: cannot read it as {ext[1:].upper()} ({why}); give an image that "
                "Image.save wrote"
            ) from None
        if stack.ndim != 3 or stack.shape[2] != 4 or stack.dtype.kind not in "iuf":
            raise MeshlightError(
                f"{p}: expected an (H, W, 4) rgb + mask stack of numbers, got {stack.shape} "
                f"{stack.dtype}"
            )
        return cls(rgb=stack[..., :3].astype(np.float64), mask=stack[..., 3].astype(np.float64))

    @classmethod
    def _from_png(cls, data: bytes) -> Image:
        from PIL import Image as PILImage

        with PILImage.open(BytesIO(data)) as im:
            if "A" in im.getbands():
                rgba = np.asarray(im.convert("RGBA"), dtype=np.float64) / 255.0
                mask = rgba[..., 3]
                return cls(rgb=rgba[..., :3] * mask[..., None], mask=mask)
            rgb = np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
        return cls(rgb=rgb, mask=np.ones(rgb.shape[:2]))
