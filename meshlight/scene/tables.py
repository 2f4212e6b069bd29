"""The view and lighting tables: ``[camera]``, ``[image]``, ``[render]``, ``[light_model]``,
``[[lights]]``, ``[material]`` (and ``[back_material]``), ``[color_material]``, ``[fog]`` and
``[shadow_map]``, one frozen dataclass each.

Names and defaults follow OpenGL's fixed-function state (gluLookAt, gluPerspective,
glLightModel, glLight, glMaterial, glFog). Angles are degrees, as in the file (``fovy``,
``spot_cutoff``). A new key is one field with its default and its check in
``__post_init__``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ..vocabulary import (
    AREA_SHAPES,
    COLOR_CONTROLS,
    COLOR_MATERIAL_FACES,
    COLOR_MATERIAL_MODES,
    FLAT_SOURCES,
    FOG_MODES,
    INTERPOLATIONS,
    LIGHT_SPACES,
    REFLECTIONS,
    RENDER_METHODS,
    SHADINGS,
    SHADOW_METHODS,
)
from .checker import Checker

MAX_IMAGE_SIZE = 16384
"""The largest image width or height, in pixels."""

MAX_COLOUR = 1e6
"""The largest light, material or light-model colour component. The renderer evaluates the
lighting equation in float32 (largest 3.4e38): products of two colours (<= 1e12) times an
attenuation factor (<= 1e25, see ``renderer.lights``), summed over the lights, stay finite."""

MAX_COORDINATE = 1e15
"""The largest camera or light coordinate: squared distances (<= 1e30) stay finite in
float32, the precision of eye space."""

MAX_TRACE_DEPTH = 16
"""The most mirror and refraction bounces ``render.max_depth`` may ask the ray tracer for
(each bounce level is one wavefront of rays; 2^16 paths per pixel at most, were every hit
both a mirror and glass)."""

MAX_AREA_SAMPLES = 1024
"""The most stratified samples ``lights[i].area.samples`` may ask for (32 x 32 strata)."""

MIN_DIRECTION = 1e-30
"""A direction (a directional light, a spot direction) needs a component at least this
large: a smaller one is below float32's range, where it has no direction left."""


def _scale_free(v):
    """v (3,) divided by its largest component magnitude (1.0 for the zero vector), so
    lengths and cross products of it neither over- nor underflow."""
    biggest = max(abs(x) for x in v) or 1.0
    return [x / biggest for x in v]


def _bounded(c, name, values, limit=MAX_COORDINATE):
    if max(abs(x) for x in values) > limit:
        raise c.fail(name, f"components must lie in [-{limit:g}, {limit:g}], got {list(values)}")


def _direction(c, name, values):
    biggest = max(abs(x) for x in values)
    if biggest < MIN_DIRECTION or biggest > 1 / MIN_DIRECTION:
        raise c.fail(
            name,
            f"its largest component must lie in [{MIN_DIRECTION:g}, {1 / MIN_DIRECTION:g}] "
            f"in magnitude (it is only a direction: scale it), got {list(values)}",
        )


@dataclass(frozen=True)
class Camera:
    """``[camera]``: gluLookAt(eye, target, up) + gluPerspective(fovy degrees, near, far)."""

    _KEY: ClassVar[str] = "camera"
    eye: tuple[float, float, float] = (0.0, 0.0, 4.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fovy: float = 30.0
    near: float = 0.1
    far: float = 100.0

    def __post_init__(self) -> None:
        c = Checker(self)
        eye, target, up = (c.vector(n, (3,)) for n in ("eye", "target", "up"))
        c.number("fovy", 0.0, 180.0, lo_open=True, hi_open=True)
        near = c.number("near", 0.0, None, lo_open=True)
        far = c.number("far", 0.0, None, lo_open=True)
        if not near < far:
            raise c.fail("far", f"need near < far, got near={near:g}, far={far:g}")
        for name, v in (("eye", eye), ("target", target)):
            _bounded(c, name, v)
        f = _scale_free([t - e for t, e in zip(target, eye, strict=True)])
        up = _scale_free(up)
        nf = math.sqrt(sum(x * x for x in f))
        if nf == 0.0:
            raise c.fail("target", f"must differ from camera.eye, both are {list(eye)}")
        nu = math.sqrt(sum(x * x for x in up))
        if nu == 0.0:
            raise c.fail("up", "must not be the zero vector")
        cross = (
            f[1] * up[2] - f[2] * up[1],
            f[2] * up[0] - f[0] * up[2],
            f[0] * up[1] - f[1] * up[0],
        )
        if math.sqrt(sum(x * x for x in cross)) <= 1e-9 * nf * nu:
            raise c.fail("up", "is parallel to the viewing direction (target - eye)")


@dataclass(frozen=True)
class ImageSpec:
    """``[image]``: size in pixels, background colour, ``samples`` x ``samples`` per pixel."""

    _KEY: ClassVar[str] = "image"
    width: int = 512
    height: int = 512
    background: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    samples: int = 1

    def __post_init__(self) -> None:
        c = Checker(self)
        c.integer("width", 1, MAX_IMAGE_SIZE)
        c.integer("height", 1, MAX_IMAGE_SIZE)
        c.color("background", hi=1.0)
        c.integer("samples", 1, 16)


@dataclass(frozen=True)
class RenderSpec:
    """``[render]``: shading, specular reflection model, colour interpolation, culling,
    where flat shading lights a face (``flat_source``), the render ``method`` (rasterizer
    or ray tracer, with its ``max_depth`` of bounces) and the rasterizer's ``shadows``
    (``SHADOW_METHODS``)."""

    _KEY: ClassVar[str] = "render"
    shading: str = "gouraud"
    reflection: str = "blinn-phong"
    interpolation: str = "perspective"
    cull_backfaces: bool = True
    method: str = "raster"
    max_depth: int = 5
    flat_source: str = "centroid"
    shadows: str = "none"

    def __post_init__(self) -> None:
        c = Checker(self)
        shading = c.choice("shading", SHADINGS)
        c.choice("reflection", REFLECTIONS)
        c.choice("interpolation", INTERPOLATIONS)
        c.boolean("cull_backfaces")
        method = c.choice("method", RENDER_METHODS)
        c.integer("max_depth", 0, MAX_TRACE_DEPTH)
        if method == "raytrace" and shading != "phong":
            raise c.fail(
                "shading",
                f'is "{shading}"; the ray tracer lights every hit with the interpolated '
                'normal: set "phong" with method "raytrace"',
            )
        c.choice("flat_source", FLAT_SOURCES)
        shadows = c.choice("shadows", SHADOW_METHODS)
        if method == "raytrace" and shadows == "map":  # (it was ignored: shadow rays were cast)
            raise c.fail(
                "shadows",
                'is "map", the rasterizer\'s shadow maps; the ray tracer always casts shadow '
                'rays: leave it out (or "ray") with method "raytrace"',
            )


@dataclass(frozen=True)
class LightModel:
    """``[light_model]`` (glLightModel): global ambient, local viewer, two-sided lighting,
    colour control (a separate specular colour)."""

    _KEY: ClassVar[str] = "light_model"
    ambient: tuple[float, float, float, float] = (0.2, 0.2, 0.2, 1.0)
    local_viewer: bool = False
    two_side: bool = False
    color_control: str = "single_color"

    def __post_init__(self) -> None:
        c = Checker(self)
        c.color("ambient", hi=MAX_COLOUR)
        c.boolean("local_viewer")
        c.boolean("two_side")
        c.choice("color_control", COLOR_CONTROLS)


@dataclass(frozen=True)
class AreaSpec:
    """``lights[i].area``: makes the light an area light, a rectangle or disc centred at the
    light's position (w = 1) facing ``normal`` (it emits to that side only), sampled at
    ``samples`` stratified points (a square number: n x n strata). A rectangle is ``size``
    (width, height), its width along ``up`` x ``normal``; a disc has ``radius``."""

    _KEY: ClassVar[str] = "light.area"
    shape: str = "rectangle"
    normal: tuple[float, float, float] = (0.0, 0.0, -1.0)
    size: tuple[float, float] = (1.0, 1.0)
    radius: float = 0.5
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    samples: int = 16

    def __post_init__(self) -> None:
        c = Checker(self)
        c.choice("shape", AREA_SHAPES)
        normal = c.vector("normal", (3,))
        if all(v == 0.0 for v in normal):
            raise c.fail("normal", "must not be the zero vector")
        _direction(c, "normal", normal)
        w, h = c.vector("size", (2,))
        if not (w > 0 and h > 0):
            raise c.fail("size", f"must be 2 numbers > 0, got {[w, h]}")
        _bounded(c, "size", (w, h))
        c.number("radius", 0.0, MAX_COORDINATE, lo_open=True)
        up = c.vector("up", (3,))
        n, u = _scale_free(normal), _scale_free(up)
        cross = (n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0])
        norms = math.sqrt(sum(x * x for x in n)) * math.sqrt(sum(x * x for x in u))
        if not math.sqrt(sum(x * x for x in cross)) > 1e-9 * norms:
            raise c.fail("up", "is zero or parallel to the normal; choose another up")
        samples = c.integer("samples", 1, MAX_AREA_SAMPLES)
        if math.isqrt(samples) ** 2 != samples:
            raise c.fail(
                "samples", f"must be a square (n x n strata: 1, 4, 9, 16, ...), got {samples}"
            )

    @property
    def strata(self) -> int:
        """n: the samples are an n x n grid of strata."""
        return math.isqrt(self.samples)


@dataclass(frozen=True)
class Light:
    """One ``[[lights]]`` table (glLight).

    ``space`` "world" (set after gluLookAt) or "eye" (a headlight); ``position`` (x, y, z, w)
    with w = 0 directional (towards x, y, z) or w = 1 positional; ``spot_cutoff`` degrees
    (180 = no spot, else [0, 90]) and ``attenuation`` (k0, k1, k2) for
    1 / (k0 + k1 d + k2 d^2) act on positional lights only (a directional light accepts and
    ignores them, as OpenGL). The defaults are GL_LIGHT0's except
    ``space`` (see ``meshlight.scene``); GL_LIGHT1.. diffuse/specular are ``DARK``.
    """

    _KEY: ClassVar[str] = "light"
    space: str = "world"
    position: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 0.0)
    ambient: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    diffuse: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    specular: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    spot_direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    spot_exponent: float = 0.0
    spot_cutoff: float = 180.0
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)
    area: AreaSpec | None = None

    DARK: ClassVar[tuple[float, float, float, float]] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        c = Checker(self)
        c.choice("space", LIGHT_SPACES)
        x, y, z, w = c.vector("position", (4,))
        if w not in (0.0, 1.0):
            raise c.fail("position", f"w must be 0 (directional) or 1 (positional), got {w:g}")
        if w == 0.0 and x == y == z == 0.0:
            raise c.fail("position", "light with a zero direction (x, y, z all 0 with w = 0)")
        if w == 0.0:
            _direction(c, "position", (x, y, z))
        else:
            _bounded(c, "position", (x, y, z))
        for name in ("ambient", "diffuse", "specular"):
            c.color(name, hi=MAX_COLOUR)
        spot_direction = c.vector("spot_direction", (3,))
        if all(v == 0.0 for v in spot_direction):
            raise c.fail("spot_direction", "must not be the zero vector")
        _direction(c, "spot_direction", spot_direction)
        c.number("spot_exponent", 0.0, 128.0)
        cutoff = c.number("spot_cutoff")
        if not (0.0 <= cutoff <= 90.0 or cutoff == 180.0):
            raise c.fail("spot_cutoff", f"must lie in [0, 90] or be exactly 180, got {cutoff:g}")
        att = c.vector("attenuation", (3,))
        if min(att) < 0.0 or max(att) == 0.0:
            raise c.fail("attenuation", f"must be >= 0 and not all zero, got {list(att)}")
        if any(k != 0.0 and not (1e-30 <= k <= 1e30) for k in att):
            raise c.fail(
                "attenuation",
                "each coefficient must be 0 or lie in [1e-30, 1e30] (float32's range, where "
                f"the lighting is computed), got {list(att)}",
            )
        if c.table("area") is not None:
            if w != 1.0:
                raise c.fail("area", "an area light needs a position (w = 1), its centre")
            if cutoff != 180.0:
                raise c.fail("area", "an area light cannot be a spot (spot_cutoff must be 180)")

    @staticmethod
    def defaults(index: int) -> dict:
        """The defaults of the ``index``-th listed light that differ from the field defaults:
        GL_LIGHT1.. are dark (diffuse = specular = ``DARK``)."""
        return {} if index == 0 else {"diffuse": Light.DARK, "specular": Light.DARK}

    @property
    def is_directional(self) -> bool:
        return self.position[3] == 0.0

    @property
    def is_spot(self) -> bool:
        """A positional light with a cone (a directional light ignores its cutoff)."""
        return self.spot_cutoff != 180.0 and not self.is_directional

    @property
    def is_area(self) -> bool:
        return self.area is not None


GL_DEFAULT_LIGHT = Light(space="eye")
"""OpenGL's GL_LIGHT0 as a scene with no ``[[lights]]`` has it: a white headlight."""


@dataclass(frozen=True)
class Material:
    """``[material]`` (glMaterial GL_FRONT_AND_BACK, or GL_FRONT with a ``[back_material]``,
    the same table for GL_BACK); ``shininess`` in [0, 128].

    Not OpenGL state, for the ray tracer only: ``reflectivity`` r (the share of the mirror
    image), ``transparency`` t (the share of the refracted image), r + t <= 1, the rest
    (1 - r - t) the local lit colour; ``ior`` the index of refraction (> 0) inside the
    surface, the outside being 1."""

    _KEY: ClassVar[str] = "material"
    ambient: tuple[float, float, float, float] = (0.2, 0.2, 0.2, 1.0)
    diffuse: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    specular: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    emission: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    shininess: float = 0.0
    reflectivity: float = 0.0
    transparency: float = 0.0
    ior: float = 1.5

    def __post_init__(self) -> None:
        c = Checker(self)
        for name in ("ambient", "diffuse", "specular", "emission"):
            c.color(name, hi=MAX_COLOUR)
        c.number("shininess", 0.0, 128.0)
        r = c.number("reflectivity", 0.0, 1.0)
        t = c.number("transparency", 0.0, 1.0)
        if r + t > 1.0:
            raise c.fail(
                "transparency",
                f"reflectivity + transparency must be at most 1, got {r:g} + {t:g} = {r + t:g}",
            )
        c.number("ior", 0.0, 1e3, lo_open=True)


@dataclass(frozen=True)
class ColorMaterial:
    """``[color_material]`` (glEnable(GL_COLOR_MATERIAL) + glColorMaterial(face, mode)): the
    mesh's vertex colours replace the material term ``mode`` of the sides ``face``, per
    vertex, before lighting. The table's presence turns it on; the mesh needs colours."""

    _KEY: ClassVar[str] = "color_material"
    mode: str = "ambient_and_diffuse"
    face: str = "front_and_back"

    def __post_init__(self) -> None:
        c = Checker(self)
        c.choice("mode", COLOR_MATERIAL_MODES, suggest=True)
        c.choice("face", COLOR_MATERIAL_FACES, suggest=True)

    @property
    def terms(self) -> tuple[str, ...]:
        """The material terms the colour replaces (``Material`` field names)."""
        return ("ambient", "diffuse") if self.mode == "ambient_and_diffuse" else (self.mode,)


@dataclass(frozen=True)
class Fog:
    """``[fog]`` (glFog): f of z = |z_eye| by ``mode``; final = f c + (1 - f) ``color``."""

    _KEY: ClassVar[str] = "fog"
    mode: str = "linear"
    color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    start: float = 0.0
    end: float = 1.0
    density: float = 1.0

    def __post_init__(self) -> None:
        c = Checker(self)
        mode = c.choice("mode", FOG_MODES)
        c.color("color", hi=1.0)
        start = c.number("start", -MAX_COORDINATE, MAX_COORDINATE)
        end = c.number("end", -MAX_COORDINATE, MAX_COORDINATE)
        c.number("density", 0.0, 1.0 / MIN_DIRECTION)
        if mode == "linear" and start == end:
            raise c.fail("end", f"linear fog needs start != end, both are {start:g}")


MAX_SHADOW_MAP = 4096
"""The largest shadow map side, in texels: 16.8 M texels, rasterized like an image of that
size (about 80 bytes a texel at the peak: 1.3 GiB)."""

DEPTH_UNIT = 2.0**-24
"""glPolygonOffset's unit r: the smallest resolvable depth difference of a 24-bit depth
buffer (what Mesa's llvmpipe uses for GL_DEPTH_COMPONENT24)."""


@dataclass(frozen=True)
class ShadowMapSpec:
    """``[shadow_map]``: the shadow maps of ``render.shadows = "map"``: ``size`` x ``size``
    texels per map (per cube face for point lights); the depth written into the map is
    offset as glPolygonOffset(slope_bias, bias) does: by slope_bias m + bias r, m the
    triangle's largest depth slope per texel, r = ``DEPTH_UNIT``; ``pcf``: a pcf x pcf
    texel neighbourhood compared and averaged (percentage-closer filtering; 1: one
    texel)."""

    _KEY: ClassVar[str] = "shadow_map"
    size: int = 1024
    bias: float = 4.0
    slope_bias: float = 1.5
    pcf: int = 1

    def __post_init__(self) -> None:
        c = Checker(self)
        c.integer("size", 1, MAX_SHADOW_MAP)
        c.number("bias", 0.0, 1.0 / DEPTH_UNIT)
        c.number("slope_bias", 0.0, 1000.0)
        c.integer("pcf", 1, 16)
