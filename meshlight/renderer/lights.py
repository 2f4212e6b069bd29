"""Lights in eye space, and one small function per kind of light, all with one interface.

``eye_space_lights`` turns a scene's lights into ``EyeLights`` (eye space, as glLightfv
after gluLookAt). Each light has a kind (``LIGHT_KINDS``), which says how it reaches a point:

- "directional" (position w = 0): from one direction, unattenuated (OpenGL ignores its
  attenuation); a spot cone on it gives one factor for all points (see ``directional``);
- "point" (w = 1, spot cutoff 180): from its position, attenuated by
  1 / (k0 + k1 d + k2 d^2) at distance d;
- "spot" (w = 1, cutoff in [0, 90]): a point light times the spot factor
  max(-l . s, 0)^exponent inside its cone (l . s >= cos cutoff), 0 outside;
- "area" (a scene light with an ``area`` table): one of the n x n stratified samples of a
  rectangle or disc light. ``eye_space_lights`` expands an area light of colours (A, D, S)
  into n^2 lights of colours (A, D, S) / n^2, one per stratum; each is a point light at a
  point of its stratum, attenuated as a point light and by the emitter's cosine
  max(-l . n_a, 0) (n_a the side the light faces): d_m D cos(theta) cos(theta') / d^2 per
  unit of colour with attenuation (0, 0, 1), the radiance pi D / A of Mitsuba's ``area``
  emitter on a diffuse surface. Where in its stratum the sample lies is the ``Surface``'s
  ``jitter``: None (the stratum's centre, the same points for every surface point: what the
  rasterizer uses, without shadows) or a random (u, v) per point (a randomly shifted grid,
  as the ray tracer samples: unbiased, the noise falling with the samples).

Visibility (shadows) is not a kind's business: the lighting equation takes a (k, L) factor
per point and light (``lighting.light``), and ``EyeLight.towards`` says where to aim the
shadow ray that decides it.

Every kind is a function ``reach(surface, light) -> Incidence``: the unit direction to the
light at each point, n . l, and the attenuation x spot factor. The lighting equation
(``lighting.py``) sums the lights' terms from these alone, so no call site needs to know
which kind a light is ("the call sites should not need to know the light type", as
PyTorch3D's lights say). A new kind of light is one function and one ``LightKind`` entry
here (plus the scene key that asks for it and its Mesa replay).

The small row-wise kernels (``rowdot``, ``dot``, ``power_inplace``) are shared with the
lighting equation: written out per column, no BLAS (which stalls on a busy machine), fast
on the column-major arrays the shaders pass.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from functools import cached_property, lru_cache
from types import MappingProxyType

import numpy as np

from ..errors import MeshlightError
from ..scene import AreaSpec, Light

MIN_ATTENUATION_DENOMINATOR = 1e-25
"""k0 + k1 d + k2 d^2 is taken as at least this (the attenuation factor at most 1e25)."""


@dataclass(frozen=True, eq=False)
class Surface:
    """The k points being lit, in eye space: ``points`` and unit ``normals`` (k, 3) of one
    float dtype (float32 or float64), any memory layout (column-major is the fastest), and
    ``jitter`` (k, 2) in [0, 1) or None: where in its stratum each point samples an area
    light (None: the stratum's centre)."""

    points: np.ndarray
    normals: np.ndarray
    jitter: np.ndarray | None = None


@dataclass(eq=False)
class Incidence:
    """How one light reaches the k points of a ``Surface``:

    - ``n_dot_l`` (k,) n . l, not clamped (the specular term needs its sign);
    - ``to_light`` (k, 3) unit vectors from each point towards the light, or None where the
      direction is the same at every point: then ``direction`` (3,) float64, that unit
      vector (and ``to_light`` is None);
    - ``factor`` (k,) attenuation x spot factor, or None for 1 everywhere.

    Arrays are in the surface's dtype; the lighting equation may overwrite them.
    """

    n_dot_l: np.ndarray
    to_light: np.ndarray | None = None
    direction: np.ndarray | None = None
    factor: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class AreaSample:
    """One stratum of an area light, in eye space: ``shape`` ("rectangle" or "disc"),
    ``center`` (3,), ``axes`` (2, 3) the half extents (rectangle: half width and half height
    along its sides; disc: the radius along two perpendicular directions), ``normal`` (3,)
    unit (the side it shines to), and the stratum (``i``, ``j``) of its ``n`` x ``n``."""

    shape: str
    center: np.ndarray
    axes: np.ndarray
    normal: np.ndarray
    i: int
    j: int
    n: int

    def points(self, jitter: np.ndarray | None = None) -> np.ndarray:
        """The sample points: (3,) at the stratum's centre (jitter None), else (k, 3), one
        per row of jitter (k, 2) in [0, 1). The unit square's stratum maps onto a rectangle
        linearly, onto a disc by Shirley and Chiu's concentric map (strata stay compact)."""
        if jitter is None:
            u = np.array([(self.i + 0.5) / self.n, (self.j + 0.5) / self.n])
        else:
            u = np.empty((len(jitter), 2))
            np.add(jitter[:, 0], self.i, out=u[:, 0])
            np.add(jitter[:, 1], self.j, out=u[:, 1])
            u /= self.n
        a, b = 2.0 * u[..., 0] - 1.0, 2.0 * u[..., 1] - 1.0
        if self.shape == "disc":
            a, b = _concentric(a, b)
        return self.center + a[..., None] * self.axes[0] + b[..., None] * self.axes[1]


def _concentric(a, b):
    """Shirley and Chiu's map of the square [-1, 1]^2 onto the unit disc, area-preserving."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    first = np.abs(a) > np.abs(b)
    r = np.where(first, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(first, (np.pi / 4) * (b / a), np.pi / 2 - (np.pi / 4) * (a / b))
    phi = np.where(r == 0.0, 0.0, phi)
    return r * np.cos(phi), r * np.sin(phi)


@dataclass(frozen=True, eq=False)
class EyeLight:
    """One light in eye space: ``kind`` (a ``LIGHT_KINDS`` name), ``position`` (4,)
    (w = 0: xyz is the direction towards the light), ``ambient``, ``diffuse``, ``specular``
    (3,) RGB, ``spot_direction`` (3,) unit, ``spot_exponent``, ``spot_cos_cutoff`` (the
    cosine of the cutoff, -1 where it is 180), ``attenuation`` (3,) (k0, k1, k2),
    ``area`` the stratum of an "area" light (None for other kinds)."""

    kind: str
    position: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    spot_direction: np.ndarray
    spot_exponent: float
    spot_cos_cutoff: float
    attenuation: np.ndarray
    area: AreaSample | None = None

    @cached_property
    def direction(self) -> np.ndarray:
        """(3,) the unit vector of ``position``'s xyz: a directional light's direction
        towards it (made once per light, not once per block of points it lights)."""
        d = self.position[:3] / np.linalg.norm(self.position[:3])
        d.flags.writeable = False  # shared by every block's Incidence
        return d

    @cached_property
    def directional_spot(self) -> float:
        """A directional light's spot factor, one for every point (see ``directional``)."""
        if self.spot_cos_cutoff == -1.0:
            return 1.0
        c = float(-(self.direction @ self.spot_direction))  # >= cos(cutoff) >= 0 inside
        e = self.spot_exponent
        return 0.0 if c < self.spot_cos_cutoff else (1.0 if e == 0.0 else c**e)

    def reach(self, surface: Surface) -> Incidence:
        """How this light reaches the surface's points (its kind's function)."""
        return LIGHT_KINDS[self.kind].reach(surface, self)

    def towards(self, points: np.ndarray, jitter: np.ndarray | None = None):
        """Where a shadow ray from each of the points (k, 3) must look: (vectors (k, 3) from
        the point towards the light, not unit; lengths (k,) to the light along them, inf
        for a directional light). Area lights aim at the sample ``reach`` lights with for
        the same ``jitter``."""
        p = np.asarray(points, dtype=np.float64)
        if self.kind == "directional":
            d = np.broadcast_to(self.position[:3], p.shape).copy()
            return d, np.full(len(p), np.inf)
        target = self.position[:3] if self.area is None else self.area.points(jitter)
        d = target - p
        return d, np.sqrt(rowdot(d, d))


@dataclass(frozen=True, eq=False)
class EyeLights:
    """All lights of a scene, already in eye space (L lights): stacked float64 arrays, and
    one ``EyeLight`` per light by index or iteration.

    kind (L,) tuple of ``LIGHT_KINDS`` names; position (L, 4) (w = 0 directional: xyz is the
    direction towards the light); ambient, diffuse, specular (L, 3) RGB; spot_direction
    (L, 3) unit; spot_exponent (L,); spot_cos_cutoff (L,) -1 where the cutoff is 180;
    attenuation (L, 3) (k0, k1, k2).
    """

    kind: tuple[str, ...]
    position: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    spot_direction: np.ndarray
    spot_exponent: np.ndarray
    spot_cos_cutoff: np.ndarray
    attenuation: np.ndarray
    area: tuple[AreaSample | None, ...] = ()
    source: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.kind)

    def __getitem__(self, i: int) -> EyeLight:
        return EyeLight(
            kind=self.kind[i],
            position=self.position[i],
            ambient=self.ambient[i],
            diffuse=self.diffuse[i],
            specular=self.specular[i],
            spot_direction=self.spot_direction[i],
            spot_exponent=float(self.spot_exponent[i]),
            spot_cos_cutoff=float(self.spot_cos_cutoff[i]),
            attenuation=self.attenuation[i],
            area=self.area[i] if self.area else None,
        )

    def __iter__(self) -> Iterator[EyeLight]:
        return iter(self._each)

    @cached_property
    def _each(self) -> tuple[EyeLight, ...]:
        # made once: each light's derived values (EyeLight's cached properties) then are
        # worked out once per frame, not once per call of the kernel
        return tuple(self[i] for i in range(len(self)))

    def moved(self, rigid: np.ndarray) -> EyeLights:
        """The same lights moved by a rigid motion ``rigid`` (4, 4) (the inverse view takes
        them back to the world): positions as homogeneous points, spot directions, area
        centres, axes and normals turned with them. Where a shadow ray aims
        (``EyeLight.towards``) moves with them, jitter for jitter."""
        rigid = np.asarray(rigid, dtype=np.float64)
        R = rigid[:3, :3]
        area = tuple(
            None
            if a is None
            else AreaSample(
                a.shape, R @ a.center + rigid[:3, 3], a.axes @ R.T, R @ a.normal, a.i, a.j, a.n
            )
            for a in self.area
        )
        return replace(
            self,
            position=self.position @ rigid.T,
            spot_direction=self.spot_direction @ R.T,
            area=area,
        )

    @property
    def use_points(self) -> bool:
        """Whether any light's reach depends on where the points are (not only their
        normals): shaders skip computing eye-space positions when none does."""
        return any(LIGHT_KINDS[k].uses_points for k in self.kind)


def light_kind(li: Light) -> str:
    """The kind of a scene light: "area" (with an ``area`` table), "directional" (w = 0),
    "spot" (w = 1 with a cutoff other than 180) or "point"."""
    if li.area is not None:
        return "area"
    if li.position[3] == 0.0:
        return "directional"
    return "point" if li.spot_cutoff == 180.0 else "spot"


def eye_space_lights(lights: Sequence[Light], view: np.ndarray) -> EyeLights:
    """Stack scene lights into eye space.

    ``view`` (4, 4) is the world -> eye matrix (gluLookAt). "world" lights are transformed as
    glLightfv after gluLookAt: the position (homogeneous, so w = 0 directions rotate only) by
    the full matrix, the spot direction (and an area light's normal and up) by its upper
    3x3; "eye" lights are taken as they are. An area light becomes one light per stratum
    (see the module doc), its colours divided among them.

    Scene lights are frozen tables: the result for the same lights and view (a stream of
    frames of one scene) is made once and shared (``_shared_eye_lights``), its arrays
    read-only.
    """
    view = np.asarray(view, dtype=np.float64)
    if view.shape != (4, 4) or not np.isfinite(view).all():
        raise MeshlightError(f"eye_space_lights: view must be a finite (4, 4) matrix, got {view}")
    lights = tuple(lights)
    try:
        key = hash(lights)
    except TypeError:  # (not scene tables)
        key = None
    if key is None:
        return _eye_space_lights(lights, view)
    return _shared_eye_lights(lights, view.tobytes())


@lru_cache(maxsize=16)
def _shared_eye_lights(lights: tuple[Light, ...], view: bytes) -> EyeLights:
    """``_eye_space_lights`` of hashable lights and a view's bytes, kept for the next
    frames, every array read-only down to the memory's owner (``mesh.frozen``: they are
    views of arrays made here, so no caller can change what the others see)."""
    out = _eye_space_lights(lights, np.frombuffer(view).reshape(4, 4))
    for f in fields(out):
        a = getattr(out, f.name)
        while isinstance(a, np.ndarray):
            a.flags.writeable = False
            a = a.base
    return out


def _eye_space_lights(lights: tuple[Light, ...], view: np.ndarray) -> EyeLights:
    """``eye_space_lights``, made afresh (view a finite (4, 4) matrix)."""
    n = len(lights)
    pos = np.array([li.position for li in lights], dtype=np.float64).reshape(n, 4)
    spot = np.array([li.spot_direction for li in lights], dtype=np.float64).reshape(n, 3)
    world = np.array([li.space == "world" for li in lights], dtype=bool)
    pos[world] = pos[world] @ view.T
    spot[world] = spot[world] @ view[:3, :3].T
    spot /= np.linalg.norm(spot, axis=1, keepdims=True)
    cutoff = np.array([li.spot_cutoff for li in lights], dtype=np.float64)
    out = EyeLights(
        kind=tuple(light_kind(li) for li in lights),
        position=pos,
        ambient=np.array([li.ambient[:3] for li in lights], dtype=np.float64).reshape(n, 3),
        diffuse=np.array([li.diffuse[:3] for li in lights], dtype=np.float64).reshape(n, 3),
        specular=np.array([li.specular[:3] for li in lights], dtype=np.float64).reshape(n, 3),
        spot_direction=spot,
        spot_exponent=np.array([li.spot_exponent for li in lights], dtype=np.float64),
        spot_cos_cutoff=np.where(cutoff != 180.0, np.cos(np.radians(cutoff)), -1.0),
        attenuation=np.array([li.attenuation for li in lights], dtype=np.float64).reshape(n, 3),
    )
    if "area" not in out.kind:
        return out
    rotation = view[:3, :3]
    strata = [
        _strata(li.area, pos[i, :3], rotation if li.space == "world" else np.eye(3))
        if li.area is not None
        else [None]
        for i, li in enumerate(lights)
    ]
    rows = np.repeat(np.arange(n), [len(s) for s in strata])
    share = np.concatenate([np.full(len(s), 1.0 / len(s)) for s in strata])[:, None]
    return EyeLights(
        kind=tuple(out.kind[i] for i in rows),
        position=out.position[rows],
        ambient=out.ambient[rows] * share,
        diffuse=out.diffuse[rows] * share,
        specular=out.specular[rows] * share,
        spot_direction=out.spot_direction[rows],
        spot_exponent=out.spot_exponent[rows],
        spot_cos_cutoff=out.spot_cos_cutoff[rows],
        attenuation=out.attenuation[rows],
        area=tuple(a for s in strata for a in s),
        source=rows.astype(np.int64),
    )


def area_frame(area: AreaSpec) -> np.ndarray:
    """(3, 3) columns: the unit width direction up x normal, the height direction
    normal x width, and the unit normal (right-handed), in the light's space."""
    normal = np.asarray(area.normal, dtype=np.float64)
    normal = normal / np.linalg.norm(normal)
    x = np.cross(np.asarray(area.up, dtype=np.float64), normal)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(normal, x), normal])


def _strata(area: AreaSpec, center: np.ndarray, rotation: np.ndarray) -> list[AreaSample]:
    """The n x n ``AreaSample``s of one area light centred at ``center`` (eye space), its
    frame turned by ``rotation`` (3, 3) into eye space."""
    frame = rotation @ area_frame(area)
    if area.shape == "rectangle":
        half = np.array([area.size[0], area.size[1]]) / 2.0
    else:
        half = np.array([area.radius, area.radius])
    axes = (frame[:, :2] * half).T
    n = area.strata
    return [
        AreaSample(area.shape, center, axes, frame[:, 2], i, j, n)
        for j in range(n)
        for i in range(n)
    ]


# ---- the kinds ---------------------------------------------------------------------------


def directional(surface: Surface, li: EyeLight) -> Incidence:
    """A light at infinity: one direction for every point, no attenuation. A spot cone on it
    (cutoff other than 180) gives one factor for every point, (-l . s)^exponent inside the
    cone and 0 outside, as the GL specification's spot formula and Mesa take it for w = 0
    (l is the same everywhere)."""
    d = li.direction
    factor = None
    if li.directional_spot != 1.0:
        factor = np.full(len(surface.normals), li.directional_spot, dtype=surface.normals.dtype)
    return Incidence(n_dot_l=dot(surface.normals, d), direction=d, factor=factor)


def point(surface: Surface, li: EyeLight) -> Incidence:
    """A light at a position: the unit vector to it per point, attenuated by
    1 / (k0 + k1 d + k2 d^2) (no division where the factor is GL's default 1)."""
    return _positional(surface, li.position[:3], li.attenuation)


def _positional(surface: Surface, at: np.ndarray, attenuation) -> Incidence:
    """A light at ``at`` ((3,), or (k, 3) one position per point): see ``point``."""
    p, nrm = surface.points, surface.normals
    t = nrm.dtype.type
    lvec = at.astype(nrm.dtype) - p  # (k, 3), normalised below
    d2 = rowdot(lvec, lvec)
    d = np.sqrt(d2)
    with np.errstate(divide="ignore"):
        inv = 1.0 / d
    inv[d == 0.0] = 0.0  # a point at the light: no direction, n . l = 0
    lvec *= inv[:, None]
    factor = None
    k0, k1, k2 = attenuation
    if not (k0 == 1.0 and k1 == 0.0 and k2 == 0.0):
        factor = d2  # (d2 is not needed any more: reused in place)
        factor *= t(k2)
        d *= t(k1)
        factor += d
        factor += t(k0)
        # a denominator below this (a light touching the surface with k0 = 0, or one that
        # underflowed float32) would make the factor inf and inf x 0 NaN; at most 1e25, with
        # colours <= 1e6 (scene checks), every term stays finite and the clamped colour is 1
        np.maximum(factor, t(MIN_ATTENUATION_DENOMINATOR), out=factor)
        np.reciprocal(factor, out=factor)
    return Incidence(n_dot_l=rowdot(nrm, lvec), to_light=lvec, factor=factor)


def spot(surface: Surface, li: EyeLight) -> Incidence:
    """A point light inside its cone: times max(-l . s, 0)^exponent where -l . s >= the
    cosine of the cutoff, 0 outside (not even its ambient term)."""
    inc = point(surface, li)
    t = surface.normals.dtype.type
    c = dot(inc.to_light, li.spot_direction)
    np.negative(c, out=c)
    inside = c >= t(li.spot_cos_cutoff)
    np.maximum(c, 0.0, out=c)
    power_inplace(c, li.spot_exponent)
    c *= inside
    inc.factor = c if inc.factor is None else np.multiply(inc.factor, c, out=inc.factor)
    return inc


def area(surface: Surface, li: EyeLight) -> Incidence:
    """One stratum of an area light: a point light at its sample point (per point with the
    surface's jitter), times the emitter's cosine max(-l . n_a, 0) (it shines to one side)."""
    inc = _positional(surface, li.area.points(surface.jitter), li.attenuation)
    c = dot(inc.to_light, li.area.normal)
    np.negative(c, out=c)
    np.maximum(c, 0.0, out=c)
    inc.factor = c if inc.factor is None else np.multiply(inc.factor, c, out=inc.factor)
    return inc


@dataclass(frozen=True)
class LightKind:
    """A kind of light: its ``name``, ``reach`` (see ``Incidence``) and ``uses_points``:
    whether its reach depends on the points' positions (else on the normals alone)."""

    name: str
    reach: Callable[[Surface, EyeLight], Incidence]
    uses_points: bool


LIGHT_KINDS: Mapping[str, LightKind] = MappingProxyType(
    {
        k.name: k
        for k in (
            LightKind("directional", directional, uses_points=False),
            LightKind("point", point, uses_points=True),
            LightKind("spot", spot, uses_points=True),
            LightKind("area", area, uses_points=True),
        )
    }
)


# ---- row-wise kernels --------------------------------------------------------------------


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of two (k, 3) arrays -> (k,), written out per column."""
    out = a[:, 0] * b[:, 0]
    out += a[:, 1] * b[:, 1]
    out += a[:, 2] * b[:, 2]
    return out


def dot(a: np.ndarray, v) -> np.ndarray:
    """a (k, 3) . v (3,) -> (k,) in a's dtype, written out per column."""
    t = a.dtype.type
    out = a[:, 0] * t(v[0])
    out += a[:, 1] * t(v[1])
    out += a[:, 2] * t(v[2])
    return out


def power_inplace(x: np.ndarray, exponent) -> None:
    """x <- x ** exponent for x >= 0, exponent >= 0 a float, or (k,) one per element of x, or
    a list of (slice, float) pairs, one exponent per stretch of x (the slices cover x)
    (float32: exp(e log x), NumPy's float32 power is ~50x slower; relative error ~ e * 1e-7,
    below float32 colour resolution). 0 ** 0 is 1, as GL's spot and specular powers take it.
    Results below 1e-15 (float32) or 1e-150 (float64) become 0 (``_flush_tiny``): invisible,
    and denormals in later products would make the matrix products ~50x slower. Every form
    gives an element the bits the float form gives it with its exponent."""
    if isinstance(exponent, list):
        _power_by_stretch(x, exponent)
        return
    if not isinstance(exponent, float | int):
        _power_per_element(x, np.asarray(exponent))
        return
    if exponent == 0.0:
        x.fill(1.0)
        return
    if x.dtype == np.float32:
        with np.errstate(divide="ignore"):
            np.log(x, out=x)
        x *= np.float32(exponent)
        np.exp(x, out=x)
    else:
        np.power(x, exponent, out=x)
    _flush_tiny(x)


def _power_by_stretch(x: np.ndarray, exponents: list) -> None:
    """``power_inplace`` with one exponent per stretch, ``exponents`` [(slice, e), ...]:
    float32 the logarithm and exp of all of x at once, only the products stretch by
    stretch (a product per stretch where a column of exponents costs a pass to write)."""
    if x.dtype == np.float32:
        with np.errstate(divide="ignore", invalid="ignore"):  # (log 0 * 0: mended below)
            np.log(x, out=x)
            for s, e in exponents:
                part = x[s]  # (multiplied in place without ``*=``'s assignment back)
                np.multiply(part, np.float32(e), part)
        np.exp(x, out=x)
    else:
        for s, e in exponents:
            np.power(x[s], float(e), out=x[s])
    _flush_tiny(x)
    for s, e in exponents:
        if e == 0.0:
            x[s] = 1.0


def _power_per_element(x: np.ndarray, exponent: np.ndarray) -> None:
    """``power_inplace`` with one exponent per element (0 ** 0 = 1 there too)."""
    if x.dtype == np.float32:
        with np.errstate(divide="ignore", invalid="ignore"):
            np.log(x, out=x)
            x *= exponent.astype(np.float32, copy=False)
        np.exp(x, out=x)
    else:
        np.power(x, exponent.astype(np.float64, copy=False), out=x)
    _flush_tiny(x)
    if not exponent.all():  # (float32: log 0 * 0 was NaN there)
        np.putmask(x, exponent == 0.0, 1.0)


def _flush_tiny(x: np.ndarray) -> None:
    """Powers below 1e-15 (float32) or 1e-150 (float64) set to +0. Float32 ones come from
    exp (never -0.0, NaN stays NaN), so a product with the mask x >= 1e-15 gives the same
    bits as a putmask at a sixth of its cost; float64 ones from np.power may be -0.0
    (0 ** 3 of a -0.0 base), which only the putmask makes +0."""
    if x.dtype == np.float32:
        np.multiply(x, x >= 1e-15, out=x)
    else:
        np.putmask(x, x < 1e-150, 0.0)
