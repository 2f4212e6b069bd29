"""OpenGL's fixed-function lighting equation (GL 2.1 spec 2.14.1), vectorised over points.

Everything is in eye space (the eye at the origin looking down -z)::

    c = e_m + a_m a_s + sum_i att_i spot_i (a_m a_i + (n . l_i)+ d_m d_i
                                            + f_i (n . h_i)+^shininess s_m s_i)

clamped to [0, 1] per channel (fog comes after, in ``fog.py``). See gl-lighting.md. How
each light reaches a point (l_i, att_i spot_i) is its kind's business (``lights.py``); the
equation here only sums the terms, so it never asks which kind a light is.

The material may differ from point to point (a ``SurfaceMaterial`` with (k, 3) terms and
(k,) shininess: several objects, back materials, vertex colours), so one call lights points
of different materials; with one material (a scene ``Material`` or a uniform
``SurfaceMaterial``) the work per light is that of the plain equation.

Note for the rasterizer: ``light`` never flips normals. Two-sided lighting
(``light_model.two_side``) is the caller's job: negate the normals of back-facing points
before calling (one-sided lighting lights back faces with +n, as OpenGL does).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import MeshlightError
from ..scene import LightModel, Material
from ..vocabulary import REFLECTIONS
from .lights import EyeLights, Incidence, Surface, dot, power_inplace, rowdot
from .materials import TERMS, MaterialIndex, MaterialRuns, SurfaceMaterial


def light(
    points_eye: np.ndarray,
    normals_eye: np.ndarray,
    lights: EyeLights,
    material: Material | SurfaceMaterial | MaterialIndex | MaterialRuns,
    light_model: LightModel,
    reflection: str = "blinn-phong",
    visibility: np.ndarray | None = None,
    jitter: np.ndarray | None = None,
    separate_specular: bool = False,
    chunk: int | None = None,
    empty: Callable[[tuple[int, int], np.dtype], np.ndarray] = np.empty,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Lit colours (k, 3) in [0, 1] of k points with unit normals, all in eye space.

    ``separate_specular`` (GL_SEPARATE_SPECULAR_COLOR): the specular terms are left out of
    the colour and returned apart, each clamped on its own: (primary, secondary), both
    (k, 3) in [0, 1]; the caller adds them per fragment (and clamps the sum).

    material: one ``Material`` for all points, or a ``SurfaceMaterial`` whose terms are (3,)
    or (k, 3) (shininess () or (k,)), one row per point, or a ``MaterialIndex`` (per-material
    tables and each point's row: products per material, gathered), or ``MaterialRuns``: the
    points in
    runs of one material each, every run lit on views in this one call (no gather, no
    per-point terms: the cheapest form for many points in a few materials).

    points_eye, normals_eye: (k, 3) float32 or float64 (the result has their dtype;
    float64 for other inputs), any memory layout (column-major is the fastest). The result
    is column-major. ``reflection`` "blinn-phong" uses (n . h)+ with the half
    vector h = normalise(l + v) (OpenGL); "phong" uses (r . v)+ with r = 2 (n . l) n - l.
    v = (0, 0, 1) for the infinite viewer, normalise(-p) with ``light_model.local_viewer``.
    Only lights are looped over; the work per light is a handful of (k,) passes.

    ``visibility`` (k, L) in [0, 1], one column per light of ``lights`` (None: every light
    reaches every point): how much of light i reaches point j (0 in its shadow, between 0
    and 1 under percentage-closer filtering or an area light). It multiplies the light's
    diffuse and specular terms, never its ambient term: in shadow a light gives only its
    ambient term (OpenGL has no shadows; this is what a shadow-mapping fragment shader
    does with the fixed-function equation).
    jitter: (k, 2) in [0, 1) or None: where each point samples the strata of area lights
    (``lights.Surface``).
    ``chunk``: the points are lit in blocks of at most this many (None: each run in one
    block), each block's colours written into the result: a speed knob only
    (``Tuning.light_chunk``), the equation is elementwise, so every bit is the same.
    ``empty(shape, dtype)``: where the result's memory comes from (C-contiguous arrays,
    uninitialised; e.g. a ``Renderer``'s pooled ``empty``).
    """
    if reflection not in REFLECTIONS:
        raise MeshlightError(f"reflection must be one of {REFLECTIONS}, got {reflection!r}")
    p = np.asarray(points_eye)
    nrm = np.asarray(normals_eye)
    dt = np.result_type(p, nrm)
    dt = dt if dt in (np.float32, np.float64) else np.dtype(np.float64)
    p = p.astype(dt, copy=False)
    nrm = nrm.astype(dt, copy=False)
    if p.ndim != 2 or p.shape[1] != 3 or nrm.shape != p.shape:
        raise MeshlightError(
            f"light: points_eye and normals_eye must both be (k, 3), got {p.shape}, {nrm.shape}"
        )
    k = len(p)
    if visibility is not None:
        visibility = _visibility(visibility, k, len(lights), dt)
    runs = _runs(material, k)
    phong = reflection == "phong"

    # column-major: one contiguous column per channel. Pooled memory (``empty``) is mapped
    # already: fresh pages of a frame's colours cost a page fault per 4 kB
    out = empty((3, k), dt).T
    secondary = out
    if separate_specular:
        secondary = empty((3, k), dt).T
        secondary.fill(0.0)

    # the points lit block by block on views of the points and of the output (the equation
    # is elementwise, so a point's colour is the same bit for bit in any block or run): a
    # light's geometry once per block, its material terms once per run inside it. Blocks
    # keep the temporaries small: a whole frame's come as fresh pages each call
    # (Tuning.light_chunk). Each EyeLight is made once, not once a block.
    lights = list(lights)
    terms = _terms(runs, lights, light_model, dt.type)
    step = max(1, k if chunk is None else chunk)
    for block, pieces in _pieces([r for r, _ in runs], terms, k, step):
        # checked block by block: no (k, 3) boolean temporaries (fresh pages each call)
        if not (_finite(p[block]) and _finite(nrm[block])):
            raise MeshlightError("light: points_eye / normals_eye contain NaN or inf")
        part = Surface(p[block], nrm[block], None if jitter is None else jitter[block])
        _light_block(
            part,
            lights,
            pieces,
            phong,
            None if visibility is None else visibility[block],
            _viewer(part, light_model.local_viewer, phong),
            out[block],
            secondary[block],
        )
        # clamped while the block is in the cache
        np.clip(out[block], 0.0, 1.0, out=out[block])
        if separate_specular:
            np.clip(secondary[block], 0.0, 1.0, out=secondary[block])
    if separate_specular:
        return out, secondary
    return out


def _finite(a: np.ndarray) -> bool:
    """Whether every element of ``a`` (k, 3) is finite. A broadcast of one row (stride 0:
    points the kernel ignores) is checked by its row: NumPy would walk it 3 elements at a
    time."""
    if a.strides[0] == 0:
        a = a[:1]
    return bool(np.isfinite(a).all())


def _pieces(runs: list[slice], terms: list[_Terms], k: int, step: int):
    """The k points in blocks of ``step`` (the last may be shorter), each with the parts of
    the ``runs`` (slices of the points, in order, with their ``terms``) inside it:
    [(block, [(slice of the block's points, their terms), ...]), ...]."""
    blocks = [(slice(a, min(a + step, k)), []) for a in range(0, k, step)]
    for run, t in zip(runs, terms, strict=True):
        for i in range(run.start // step, (run.stop - 1) // step + 1):
            block, pieces = blocks[i]
            lo, hi = max(run.start, block.start), min(run.stop, block.stop)
            whole = lo == run.start and hi == run.stop
            cut = slice(lo - block.start, hi - block.start)
            pieces.append((cut, t if whole else t.part(lo - run.start, hi - lo)))
    return blocks


def _viewer(surface: Surface, local_viewer: bool, phong: bool):
    """(v, n . v) of the surface's points: v (k, 3) unit vectors from the point to a local
    viewer (0 at the eye itself), n . v (k,) for Phong reflection only; (None, None) for
    the infinite viewer."""
    if not local_viewer:
        return None, None
    v = -surface.points
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.sqrt(rowdot(v, v))
    inv[~np.isfinite(inv)] = 0.0
    v *= inv[:, None]
    return v, rowdot(surface.normals, v) if phong else None


@dataclass(frozen=True)
class _Terms:
    """A material's terms as the equation adds them to its points, each a triple of
    channels (scalars of the points' float type, or (k,) columns of it): ``base`` the
    emission plus the scene ambient term, ``lights`` per light (ambient, diffuse, specular;
    specular None where it is 0: no specular term at all), and ``shininess`` (a float, or
    (k,) float64 one per point)."""

    base: list
    lights: list[tuple[list, list, list | None]]
    shininess: float | np.ndarray

    def part(self, start: int, n: int) -> _Terms:
        """The terms of the run's points start .. start + n: per-point columns cut to
        them, scalars kept."""
        rows = slice(start, start + n)

        def cut(x):
            return x[rows] if isinstance(x, np.ndarray) else x

        def cut3(xs):
            return None if xs is None else [cut(x) for x in xs]

        return _Terms(
            base=cut3(self.base),
            lights=[tuple(cut3(t) for t in li) for li in self.lights],
            shininess=cut(self.shininess),
        )


def _terms(runs, lights, light_model: LightModel, t) -> list[_Terms]:
    """The ``_Terms`` of each run's material (``_runs``) in the float type ``t``. Runs of
    uniform materials are done together, each product once for all of them as (runs, 3)
    tables (a product and a rounding per material either way, the same values: a run costs
    a few small array operations fewer)."""
    ms = [m for _, m in runs]
    if len(ms) == 1 or not all(isinstance(m, SurfaceMaterial) and m.uniform for m in ms):
        return [_terms_of(m, lights, light_model, t) for m in ms]
    tables = {name: np.array([getattr(m, name) for m in ms]) for name in TERMS}
    a_m = tables["ambient"]
    base = (tables["emission"] + a_m * np.asarray(light_model.ambient[:3])).astype(t)
    per_light = []
    for li in lights:
        spe = tables["specular"] * li.specular
        per_light.append(
            (
                (a_m * li.ambient).astype(t),
                (tables["diffuse"] * li.diffuse).astype(t),
                spe.astype(t),
                spe.any(axis=1),
            )
        )
    return [
        _Terms(
            base=list(base[r]),
            lights=[
                (list(a[r]), list(d[r]), list(s[r]) if any_s[r] else None)
                for a, d, s, any_s in per_light
            ],
            shininess=float(m.shininess),
        )
        for r, m in enumerate(ms)
    ]


def _terms_of(m: SurfaceMaterial | MaterialIndex, lights, light_model: LightModel, t) -> _Terms:
    """The ``_Terms`` of one material: terms (3,), or one row per point, or per material
    with an index (``MaterialIndex``)."""
    index = m.index if isinstance(m, MaterialIndex) else None
    a_m, d_m, s_m = m.ambient, m.diffuse, m.specular
    shininess = float(m.shininess) if m.shininess.ndim == 0 else m.shininess
    if index is not None:
        shininess = np.take(shininess, index)
    base = _channels(m.emission + a_m * np.asarray(light_model.ambient[:3]), t, index)
    per_light = []
    for li in lights:
        spe = s_m * li.specular
        per_light.append(
            (
                _channels(a_m * li.ambient, t, index),
                _channels(d_m * li.diffuse, t, index),
                _channels(spe, t, index) if bool(spe.any()) else None,
            )
        )
    return _Terms(base, per_light, shininess)


def _light_block(
    surface: Surface,
    lights,
    pieces: list[tuple[slice, _Terms]],
    phong,
    visibility,
    viewer,
    out,
    secondary,
) -> None:
    """The equation, unclamped, for the points of ``surface`` in runs of one material each
    (``pieces``: a slice of the points and its material's ``terms``): into ``out`` (k, 3)
    (and the specular terms into ``secondary``, which is ``out`` itself for a single
    colour). ``visibility`` (k, L) or None; ``viewer`` (v, n . v) of a local viewer
    (``light``), or (None, None). How each light reaches the points (n . l, the half
    vector's base) is worked out once for all the pieces."""
    nrm = surface.normals
    v, n_dot_v = viewer
    for r, terms in pieces:
        for ch in range(3):
            out[r, ch] = terms.base[ch]

    for i, li in enumerate(lights):
        inc = li.reach(surface)
        factor = inc.factor  # attenuation x spot factor (k,), None for 1
        n_dot_l = inc.n_dot_l
        base = lit = None
        if any(terms.lights[i][2] is not None for _, terms in pieces):
            # before n . l is clamped: f_i = 1 iff n . l > 0
            base, lit = _specular_base(nrm, inc, v, n_dot_v, phong)
        np.maximum(n_dot_l, 0.0, out=n_dot_l)
        if factor is not None:
            n_dot_l *= factor
        seen = None if visibility is None else visibility[:, i]
        if seen is not None:
            n_dot_l *= seen
        for r, terms in pieces:
            amb, dif, spe = terms.lights[i]
            f = None if factor is None else factor[r]
            spec = None
            if spe is not None:
                spec = _shine(base[r], lit[r], terms.shininess)
                if f is not None:
                    spec *= f
                if seen is not None:
                    spec *= seen[r]
            # out += factor amb + (n . l)+ factor dif + spec factor spe, channel by channel
            nl = n_dot_l[r]
            for ch in range(3):
                o = out[r, ch]
                if f is None:
                    o += amb[ch]
                else:
                    o += f * amb[ch]
                o += nl * dif[ch]
                if spec is not None:
                    secondary[r, ch] += spec * spe[ch]


def _visibility(visibility, k: int, n_lights: int, dt) -> np.ndarray:
    """visibility as a (k, L) array of dtype dt, column-major, checked."""
    vis = np.asarray(visibility)
    if vis.shape != (k, n_lights):
        raise MeshlightError(
            f"light: visibility must be (k, L) = ({k}, {n_lights}), got {vis.shape}"
        )
    vis = np.asfortranarray(vis, dtype=dt)
    if not ((vis >= 0.0) & (vis <= 1.0)).all():
        raise MeshlightError("light: visibility must lie in [0, 1] (NaN is not allowed)")
    return vis


def _runs(
    material: Material | SurfaceMaterial | MaterialIndex | MaterialRuns, k: int
) -> list[tuple[slice, SurfaceMaterial | MaterialIndex]]:
    """The k points as runs (a slice of them, its material): one run of all of them in a
    ``Material``, a ``SurfaceMaterial`` or a ``MaterialIndex`` (checked against k), or the
    runs of a ``MaterialRuns``."""
    if isinstance(material, Material):
        return [(slice(0, k), SurfaceMaterial.of(material))]
    if isinstance(material, MaterialRuns):
        return material.runs(k)
    if isinstance(material, MaterialIndex):
        d = len(material.shininess)
        shapes = [
            getattr(material, t).shape for t in ("ambient", "diffuse", "specular", "emission")
        ]
        if material.index.shape != (k,) or shapes != [(d, 3)] * 4:
            raise MeshlightError(
                f"light: a MaterialIndex of {k} points needs index ({k},) and (D, 3) tables, "
                f"got {material.index.shape} and {shapes}"
            )
        return [(slice(0, k), material)]
    if not isinstance(material, SurfaceMaterial):
        raise MeshlightError(
            "light: material must be a Material, a SurfaceMaterial or MaterialRuns, got "
            f"{type(material).__name__}"
        )
    for name in ("ambient", "diffuse", "specular", "emission", "shininess"):
        a = getattr(material, name)
        want = ((), (k,)) if name == "shininess" else ((3,), (k, 3))
        if a.shape not in want:
            raise MeshlightError(
                f"light: material.{name} must have shape {want[0]} or {want[1]} for {k} "
                f"points, got {a.shape}"
            )
    return [(slice(0, k), material)]


def _channels(x: np.ndarray, t, index: np.ndarray | None) -> list:
    """The three channels of colours ``x`` in the type ``t``: scalars of a colour (3,),
    columns (k,) of colours (k, 3) one per point, or with ``index`` (k,) of colours (D, 3)
    one per material, each point's row gathered (rounded to ``t`` first, per material: the
    same values as rounding each point's; a channel equal in every material: its scalar)."""
    if index is None:
        return [_channel(x, ch, t) for ch in range(3)]
    x = x.astype(t)
    # a channel the materials share (often: default ambient, no emission) stays a scalar
    same = (x == x[:1]).all(axis=0)
    return [x[0, ch] if same[ch] else np.take(x[:, ch], index) for ch in range(3)]


def _channel(x: np.ndarray, ch: int, t):
    """Channel ``ch`` of a colour (3,) as a scalar of type ``t``, or of colours (k, 3) as a
    (k,) column of that type."""
    return t(x[ch]) if x.ndim == 1 else x[:, ch].astype(t)


def _specular_base(nrm, inc: Incidence, v, n_dot_v, phong: bool):
    """(base, lit) of one light's specular term: base (k,) (n . h)+ (Blinn) or (r . v)+
    (Phong), lit (k,) bool n . l > 0 (f_i); ``_shine`` raises base to a shininess.

    inc: how the light reaches the points (``to_light`` per point, or one ``direction``);
    v (k, 3) unit vectors to a local viewer, or None for the infinite one (0, 0, 1), with
    n_dot_v (k,) given for Phong. May overwrite inc.to_light (the caller is done with it).
    """
    dt = nrm.dtype
    k = len(nrm)
    n_dot_l, lvec, ldir = inc.n_dot_l, inc.to_light, inc.direction
    lit = n_dot_l > 0.0
    if phong:  # r . v = 2 (n . l)(n . v) - l . v
        if v is None:
            lz = lvec[:, 2] if lvec is not None else dt.type(ldir[2])
            spec = 2.0 * n_dot_l * nrm[:, 2] - lz
        else:
            l_dot_v = rowdot(lvec, v) if lvec is not None else dot(v, ldir)
            spec = 2.0 * n_dot_l * n_dot_v - l_dot_v
    elif v is None and lvec is None:  # one direction, infinite viewer: one half vector
        h = ldir + (0.0, 0.0, 1.0)
        hn = math.sqrt(h.dot(h))  # np.linalg.norm's value (its sqrt of h . h), without its checks
        spec = dot(nrm, h / hn) if hn > 0 else np.zeros(k, dt)
    else:  # a half vector per point
        if lvec is None:
            h = v + ldir.astype(dt)
        else:
            h = lvec
            if v is None:
                h[:, 2] += 1.0
            else:
                h += v
        with np.errstate(divide="ignore", invalid="ignore"):
            hinv = 1.0 / np.sqrt(rowdot(h, h))
        hinv[~np.isfinite(hinv)] = 0.0
        spec = rowdot(nrm, h)
        spec *= hinv
    np.maximum(spec, 0.0, out=spec)
    return spec, lit


def _shine(base: np.ndarray, lit: np.ndarray, shininess) -> np.ndarray:
    """f_i (base)+^shininess (n,) of a run's points from their ``_specular_base`` (base,
    lit) (n,) (base overwritten); shininess a float for every point, or (n,) one each."""
    if isinstance(shininess, float) and shininess == 0.0:
        return lit.astype(base.dtype)
    power_inplace(base, shininess)
    base *= lit
    return base
