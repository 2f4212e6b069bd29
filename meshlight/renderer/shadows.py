"""The lights' visibility for the rasterizer's shaders (``render.shadows``, ``SHADOW_METHODS``).

``scene_visibility`` turns a scene and its occluders into a ``shaders.inputs.Visibility``
function (eye-space points -> (k, L) visibility), or None for ``"none"``:

- ``"map"``: shadow maps (``shadowmap.py``), rendered from every light when the function
  is made, compared per point (``[shadow_map]``: size, bias, slope bias, filtering);
- ``"ray"``: shadow rays through Embree (``raycast.RayScene.occluded``) from every point
  towards every light (the hybrid: visibility by rasterization, shadows by rays). A ray to a
  point or spot light ends at the light; to a directional light it goes on forever. Rays
  start ``RAY_OFFSET`` x the occluders' bounding-box diagonal from the surface, above
  Embree's float32 resolution of the scene (a surface must not shadow itself where it
  faces the light).

The occluders are every face the camera's render draws, in eye space: the mesh itself
(a sphere shadows its own far side and whatever else is in the mesh), or the merged world
of several objects.
"""

from __future__ import annotations

import numpy as np

from ..mesh import Mesh
from ..scene import Scene
from .context import Renderer
from .lights import EyeLights
from .shaders.inputs import Visibility
from .shadowmap import bounds, shadow_maps, visibility

RAY_OFFSET = 1e-5
"""Shadow rays start this fraction of the occluders' bounding-box diagonal off the surface."""


def scene_visibility(
    scene: Scene,
    points: np.ndarray,
    faces: np.ndarray,
    lights: EyeLights,
    renderer: Renderer | None = None,
) -> Visibility | None:
    """The visibility of ``lights`` (eye space) past the occluders (eye-space vertices
    ``points`` (n, 3), ``faces`` (m, 3)) by ``scene.render.shadows``; None for "none"."""
    method = scene.render.shadows
    if method == "none" or len(lights) == 0:
        return None
    if method == "map":
        maps = shadow_maps(points, faces, lights, scene.shadow_map, renderer)
        pcf = scene.shadow_map.pcf
        return lambda p: visibility(maps, p, pcf)
    return ray_visibility(points, faces, lights)


def ray_visibility(points: np.ndarray, faces: np.ndarray, lights: EyeLights) -> Visibility:
    """Shadow rays past the occluders (eye-space vertices (n, 3), faces (m, 3)) towards each
    of ``lights`` (eye space); the Embree scene is built once."""
    from .raycast import RayScene  # the optional engine, loaded only for ray shadows

    scene = RayScene(Mesh(points, faces, name="occluders"))
    diagonal = 1.0
    if len(points):
        lo, hi = bounds(points)
        diagonal = float(np.linalg.norm(hi - lo))
    t_min = RAY_OFFSET * diagonal

    def vis(p: np.ndarray) -> np.ndarray:
        out = np.ones((len(p), len(lights)))
        if len(p) == 0:
            return out
        for i, li in enumerate(lights):
            d, dist = li.towards(p)  # (an area light's stratum: its centre)
            d = np.where(dist[:, None] > 0.0, d, 1.0)
            t_max = np.maximum(dist - t_min, t_min)  # up to the light, not past it
            out[:, i] = ~scene.occluded(p, d, t_min=t_min, t_max=t_max)
        return out

    return vis
