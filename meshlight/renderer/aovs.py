"""Arbitrary output variables: per-sample images of what the rasterizer saw, made only when
asked (``render(..., aovs=...)``; they land in ``Image.extras`` under their names).

- ``"depth"``: (H s, W s) float32, GL's window z in [0, 1] (glDepthRange(0, 1): 0 at the
  near plane, 1 at the far one, not linear in distance); 1 where nothing is drawn.
- ``"normal"``: (H s, W s, 3) float32 unit world-space normals: the mesh's normals (per
  vertex or per corner) interpolated perspective-correct and renormalised, whatever the
  shading mode; 0 where nothing is drawn.
- ``"face"``: (H s, W s) int64, the index of the mesh face seen at the sample; -1 where
  nothing is drawn.

They are taken at the samples (s = ``image.samples``; the image's own size without
supersampling): a face index or a depth has no meaningful average over a pixel.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..errors import MeshlightError
from ..vocabulary import AOVS
from .fragments import Fragments
from .interpolate import at_pixels
from .shaders.inputs import EyeMesh


def check_aovs(names: Iterable[str] | str) -> tuple[str, ...]:
    """``names`` (or one name) as a tuple of AOV names (each once, in order), or a
    MeshlightError naming the unknown one and the accepted ones."""
    if isinstance(names, str):  # ("depth" is one output, not the letters d, e, p, t, h)
        names = (names,)
    try:
        names = tuple(names)
    except TypeError:
        raise MeshlightError(
            f"aovs: give a list of output names ({', '.join(AOVS)}), got {type(names).__name__}"
        ) from None
    out = []
    for name in names:
        if name not in AOVS:
            raise MeshlightError(f"aovs: unknown output {name!r}; choose from {', '.join(AOVS)}")
        if name not in out:
            out.append(name)
    return tuple(out)


def render_aovs(frags: Fragments, mesh: EyeMesh, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The AOVs ``names`` (checked names) of one frame (see the module docstring)."""
    out = {}
    for name in names:
        if name == "depth":
            out[name] = frags.depth
        elif name == "face":
            out[name] = frags.face_id
        else:
            out[name] = _normals(frags, mesh)
    return out


def _normals(frags: Fragments, mesh: EyeMesh) -> np.ndarray:
    image = np.zeros((frags.height * frags.width, 3), dtype=np.float32)
    if len(frags.pixels):
        if mesh.normal_faces is None:
            rows = frags.tri_corners
        else:
            rows = np.ascontiguousarray(mesh.normal_faces[frags.tri_face].T)
        table = np.ascontiguousarray(mesh.world_normals.T)
        n = at_pixels(frags, table, rows, "perspective", np.float32)
        length = np.sqrt(np.einsum("ij,ij->i", n, n))
        n /= np.where(length > 0, length, 1.0)[:, None]
        image[frags.pixels] = n
    return image.reshape(frags.height, frags.width, 3)
