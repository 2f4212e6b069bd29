"""Ray casting against triangle meshes through a real BVH: Intel Embree, via ``embreex``.

``RayScene(meshes)`` puts every mesh into one Embree scene (one Embree geometry per mesh, so
each hit names its object) and builds Embree's BVH once; then, for any batch of rays:

- ``intersect(origins, directions, t_min, t_max)``: the nearest hit of every ray, as ``Hits``
  (distance, object, face, barycentric weights of the face's corners);
- ``occluded(origins, directions, t_min, t_max)``: whether anything at all lies on each ray
  between t_min and t_max (Embree's any-hit query: the shadow ray, cheaper than the nearest
  hit).

What a hit means on the meshes: ``points(hits)`` (from the barycentric weights on the
float64 vertices), ``face_normals(hits)``, ``shading_normals(hits)`` (each object's normals
interpolated, as Phong shading does) and ``global_faces(hits)`` (faces of all objects
numbered in order).

``raycast(meshes, origins, directions)`` is the one-call form (it builds the BVH each time).

Conventions:

- origins and directions are (..., 3) arrays in world units that broadcast against each other
  (one origin (3,) against a camera's directions (H, W, 3), say); results have the broadcast
  leading shape. Origins must be finite; directions must be finite and non-zero, and need not
  be unit: they are normalised here, so every distance (t_min, t_max, ``Hits.distance``) is a
  Euclidean length along the ray. A shadow ray toward a light at distance d uses t_max = d.
- A triangle is hit from either side (no culling). The hit is front facing (the
  counter-clockwise side, ``meshlight.mesh``) where the direction points against the face
  normal: ``(directions * scene.face_normals(hits)).sum(-1) < 0``.
- Barycentric weights (w0, w1, w2) belong to the face's corners in the order of ``faces``:
  the hit point is w0 V[f0] + w1 V[f1] + w2 V[f2] (``RayScene.points``).
- Precision: Embree traverses and intersects in float32, and its distances and weights are
  what ``intersect`` returns (as float64): on an icosphere seen from 3 radii away, distances
  differ from the float64 answer by 1.4e-7 (median) and 1.2e-6 (99.9th percentile) radii,
  more on grazing hits (5e-5 at cos 0.003). ``precise=True`` recomputes them in float64 on
  the face Embree found (the ray against that triangle's plane), as exact as the float64
  vertices allow, in about twice the time (2.1x on 500 k rays); only which face is hit (on
  an edge shared by two faces, either) stays a float32 decision. Weights may then fall
  outside [0, 1] by float32 rounding near an edge. Embree's scene is built in robust mode
  (watertight: a ray through a shared edge or vertex of a closed mesh hits one of its faces).
- Scale: Embree's float32 intersection fails for meshes beyond about 2^42 (4e12) from the
  origin or within 2^-45 of it (its products of three coordinates leave float32); meshes
  reaching beyond 2^24, or not as far as 2^-24, are handed to it (with the rays) scaled by
  a power of two, which changes no bit of its answers, so any scale traces as unit size.
- Rays start at t_min by moving the origin forward (the embreex binding starts every ray at
  t = 0), so a ray leaving a surface needs a t_min (or an origin offset) a little above the
  float32 resolution of the scene's coordinates, as in any ray tracer. A ray from farther
  than ``FAR_ORIGIN`` (64) scene sizes starts where it comes within one scene size of the
  scene's box (computed in float64): in float32 a unit mesh seen from 1e8 away was hit on
  the wrong face, from 1e20 not at all. Along an axis that start is exact at any distance;
  an oblique ray's line is as exact there as float64 holds it (1e-16 of the distance).

Large batches are cut into chunks traced in threads (Embree runs without the GIL), as the
scene's renderer's tuning says (``Tuning.threads``, ``threaded_rays``, ``ray_chunk``).

The engine is optional: without ``embreex`` every entry point raises a one-line
``MeshlightError`` that says ``pip install "meshlight[ray]"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import MeshlightError
from ..extras import require
from ..mesh import Mesh, as_array, as_mesh, is_mesh
from .context import Renderer, default_renderer

INSTALL_HINT = 'pip install "meshlight[ray]"'


def _embreex():
    """The embreex modules (rtcore_scene, mesh_construction), or a MeshlightError saying what
    to install."""
    require("embreex", "ray casting")
    try:
        from embreex import mesh_construction, rtcore_scene
    except ImportError as exc:
        raise MeshlightError(
            f"ray casting needs Intel Embree through the embreex package, which is not "
            f"usable here ({type(exc).__name__}: {exc}); {INSTALL_HINT}"
        ) from None
    return rtcore_scene, mesh_construction


def engine_available() -> tuple[bool, str]:
    """(True, "embreex <version>") when the ray engine imports, else (False, why + hint)."""
    try:
        _embreex()
    except MeshlightError as exc:
        return False, str(exc)
    from importlib.metadata import version

    return True, f"embreex {version('embreex')}"


@dataclass(frozen=True, eq=False)
class Hits:
    """The nearest hit of each ray; every array has the rays' leading shape S.

    ``distance`` S float64: Euclidean distance from the origin to the hit, inf where the ray
    missed. ``object`` S int64: index of the mesh hit (in the ``RayScene``'s order), -1 on a
    miss. ``face`` S int64: index of the face hit in that mesh's ``faces``, -1 on a miss.
    ``barycentric`` S + (3,) float64: weights of the face's three corners (summing to 1), NaN
    on a miss.
    """

    distance: np.ndarray
    object: np.ndarray
    face: np.ndarray
    barycentric: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """S bool: where the ray hit something."""
        return self.face >= 0

    @property
    def shape(self) -> tuple[int, ...]:
        return self.distance.shape


class RayScene:
    """Meshes in one Embree BVH, built once, queried any number of times.

    meshes: a ``Mesh`` (or ``trimesh.Trimesh``) or a sequence of them (the objects of a
    scene, in world coordinates);
    ``Hits.object`` indexes this sequence. Empty meshes are allowed (nothing to hit).
    renderer: whose tuning splits big batches into threaded chunks (None: the default
    renderer, ``default_renderer``); the answers are the same for any tuning.
    """

    def __init__(self, meshes: Mesh | Sequence[Mesh], renderer: Renderer | None = None) -> None:
        rtcore_scene, mesh_construction = _embreex()
        self.renderer = default_renderer() if renderer is None else renderer
        if not is_mesh(meshes) and not isinstance(meshes, Sequence):
            raise MeshlightError(
                "raycast: give a meshlight Mesh or a trimesh.Trimesh, or a sequence of them, "
                f"got {type(meshes).__name__}"
            )
        meshes = (meshes,) if is_mesh(meshes) else tuple(meshes)
        for i, m in enumerate(meshes):
            if not is_mesh(m):
                raise MeshlightError(
                    f"raycast: meshes[{i}] is a {type(m).__name__}, not a meshlight Mesh "
                    "or a trimesh.Trimesh"
                )
        meshes = tuple(as_mesh(m) for m in meshes)
        self.meshes: tuple[Mesh, ...] = meshes
        self._scene = rtcore_scene.EmbreeScene(robust=True)
        self._exponent = _exponent(meshes)
        geometry_object = []
        for i, m in enumerate(meshes):
            if m.n_faces:
                V = np.ldexp(m.vertices, self._exponent) if self._exponent else m.vertices
                mesh_construction.TriangleMesh(
                    self._scene, V.astype(np.float32), m.faces.astype(np.int32)
                )
                geometry_object.append(i)
        # Embree geometry id -> object index (empty meshes get no geometry), -1 for a miss
        self._object_of = np.array([*geometry_object, -1], dtype=np.int64)
        # all objects' faces in one array (object 0's first), indexing all vertices
        counts = np.array([m.n_faces for m in meshes], dtype=np.int64)
        self._face_offset = np.concatenate([[0], np.cumsum(counts)])
        vertex_offset = np.cumsum([0] + [m.n_vertices for m in meshes])
        self._vertices = np.concatenate([m.vertices for m in meshes] or [np.empty((0, 3))])
        self._faces = np.concatenate(
            [m.faces + k for m, k in zip(meshes, vertex_offset, strict=False)]
            or [np.empty((0, 3), np.int64)]
        )
        self._box = _box(self._vertices if len(self._faces) else None)
        if geometry_object:  # build the BVH now (embreex commits the scene on its first query)
            self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))

    @property
    def n_faces(self) -> int:
        """Faces in all meshes together."""
        return len(self._faces)

    @cached_property
    def _planes(self) -> np.ndarray:
        """(faces, 12) per-face plane and barycentric data (``_face_planes``), on first use."""
        return _face_planes(self._vertices, self._faces)

    # -- queries ---------------------------------------------------------------------------

    def intersect(
        self, origins, directions, t_min=0.0, t_max=np.inf, precise: bool = False
    ) -> Hits:
        """The nearest hit with t_min <= distance <= t_max of every ray (see the module doc).

        origins, directions: (..., 3), broadcast together to S + (3,). t_min, t_max: numbers
        or arrays broadcasting to S (world units, along the normalised direction).
        precise: recompute distance and weights in float64 on the face hit (Embree's float32
        answers otherwise; see the module doc for what that costs and buys).
        """
        if not isinstance(precise, (bool, np.bool_)):  # ("no" is truthy: it asked for precise)
            raise MeshlightError(f"raycast: precise must be True or False, got {precise!r}")
        rays = _Rays(origins, directions, t_min, t_max)
        n = rays.n
        empty = self.renderer.empty  # recycled memory: no page faults for big batches
        out = Hits(
            distance=empty(n),
            object=empty(n, np.int64),
            face=empty(n, np.int64),
            barycentric=empty((n, 3)),
        )
        if self.n_faces:  # every row is written
            if precise:
                self._planes  # noqa: B018 (built once here, not in each thread)
            self._chunked(n, lambda sl: self._intersect_chunk(rays, sl, out, precise))
        else:
            out.distance[:], out.object[:], out.face[:], out.barycentric[:] = np.inf, -1, -1, np.nan
        s = rays.shape
        return Hits(
            distance=out.distance.reshape(s),
            object=out.object.reshape(s),
            face=out.face.reshape(s),
            barycentric=out.barycentric.reshape(*s, 3),
        )

    def occluded(self, origins, directions, t_min=0.0, t_max=np.inf) -> np.ndarray:
        """S bool: whether any face lies on each ray with t_min <= distance <= t_max (the
        any-hit query: Embree stops at the first hit it finds; no distance is reported)."""
        rays = _Rays(origins, directions, t_min, t_max)
        out = np.zeros(rays.n, dtype=bool)
        if rays.n and self.n_faces:

            def chunk(sl: slice) -> None:
                o32, d32, far32, _, _ = rays.float32(sl, self._exponent, self._box)
                hit = self._scene.run(o32, d32, dists=far32, query="OCCLUDED") >= 0
                # (Embree's any-hit query says occluded for a ray of negative length: the
                # far rays that miss the scene's box)
                np.logical_and(hit, far32 >= 0.0, out=out[sl])

            self._chunked(rays.n, chunk)
        return out.reshape(rays.shape)

    def _intersect_chunk(self, rays: _Rays, sl: slice, out: Hits, precise: bool) -> None:
        o32, d32, far32, start, moved = rays.float32(sl, self._exponent, self._box)
        r = self._scene.run(o32, d32, dists=far32, query="INTERSECT", output=True)
        prim, u, v = r["primID"], r["u"], r["v"]
        missed = prim < 0
        out.object[sl] = self._object_of[r["geomID"]]  # geomID -1 (a miss) -> the -1 sentinel
        out.face[sl] = prim
        distance = out.distance[sl]
        tfar = r["tfar"]
        if self._exponent:
            tfar = np.ldexp(tfar.astype(np.float64), -self._exponent)
        np.add(tfar, start, out=distance)
        distance[missed] = np.inf
        w = out.barycentric[sl]
        np.subtract(1.0, u, out=w[:, 0])
        w[:, 0] -= v
        w[:, 1] = u
        w[:, 2] = v
        w[missed] = np.nan
        if precise:
            hit = np.flatnonzero(~missed)
            rows = hit + sl.start
            faces = self._face_offset[out.object[rows]] + out.face[rows]
            o = rays.o[rows]
            if moved is not None:  # far rays refined from where they started, not 1e20 off
                far_rows, origins = moved
                m = far_rows[hit]
                o = np.array(o)
                o[m] = origins[hit[m]]
            t, w64 = _refine(self._planes[faces], o, rays.unit(rows))
            if moved is not None:
                t[m] += start[hit[m]]
            fine = np.isfinite(t)  # else the ray grazes its face's plane: keep Embree's answer
            out.distance[rows[fine]] = t[fine]
            out.barycentric[rows[fine]] = w64[fine]

    def _chunked(self, n: int, work) -> None:
        """work(slice) over rows [0, n): in one call, or for big batches in chunks on the
        renderer's threads (Embree and NumPy release the GIL; chunks write disjoint rows)."""
        if not n:
            return
        tuning = self.renderer.tuning
        if n < tuning.threaded_rays:
            work(slice(0, n))
            return
        step = tuning.ray_chunk
        self.renderer.map(work, [slice(a, min(a + step, n)) for a in range(0, n, step)], big=True)

    # -- what a hit means on the meshes ----------------------------------------------------

    def global_faces(self, hits: Hits) -> np.ndarray:
        """S int64: the face hit as an index into all objects' faces concatenated in order
        (object 0's faces first), -1 on misses."""
        base = self._face_offset[np.maximum(hits.object, 0)]
        return np.where(hits.hit, base + hits.face, -1).astype(np.int64)

    def points(self, hits: Hits) -> np.ndarray:
        """S + (3,) float64 hit points w0 a + w1 b + w2 c on the float64 vertices of the faces
        hit (NaN on misses)."""
        if not self.n_faces:
            return np.full((*hits.shape, 3), np.nan)
        corners = self._vertices[self._faces[np.maximum(self.global_faces(hits), 0)]]
        out = np.einsum("...k,...kj->...j", hits.barycentric, corners)
        out[~hits.hit] = np.nan
        return out

    def shading_normals(self, hits: Hits) -> np.ndarray:
        """S + (3,) float64 unit normals interpolated at the hits with the barycentric weights
        from each object's ``normals`` (per vertex, or per corner with ``normal_faces``), as
        Phong shading interpolates them; the face normal for objects without normals. NaN on
        misses."""
        if not self.n_faces:
            return np.full((*hits.shape, 3), np.nan)
        corners = self._corner_normals[np.maximum(self.global_faces(hits), 0)]
        n = np.einsum("...k,...kj->...j", np.nan_to_num(hits.barycentric), corners)
        with np.errstate(invalid="ignore", divide="ignore"):
            n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        n[~hits.hit] = np.nan
        return n

    @cached_property
    def _corner_normals(self) -> np.ndarray:
        """(faces, 3, 3): each face's three corner normals (the face normal where an object
        has none), all objects in order."""
        parts = []
        for m in self.meshes:
            if m.normals is not None:
                parts.append(m.normals[m.corner_normal_index()])
            else:
                a, b, c = (m.vertices[m.faces[:, k]] for k in range(3))
                n = np.cross(b - a, c - a)
                with np.errstate(invalid="ignore", divide="ignore"):
                    n = n / np.linalg.norm(n, axis=1, keepdims=True)
                parts.append(np.repeat(n[:, None], 3, axis=1))
        return np.concatenate(parts)

    def face_normals(self, hits: Hits) -> np.ndarray:
        """S + (3,) float64 unit geometric normals (b - a) x (c - a) of the faces hit (their
        counter-clockwise side's), NaN on misses."""
        if not self.n_faces:
            return np.full((*hits.shape, 3), np.nan)
        n = self._planes[np.maximum(self.global_faces(hits), 0), :3]
        with np.errstate(invalid="ignore", divide="ignore"):
            n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        n[~hits.hit] = np.nan
        return n


def raycast(
    meshes: Mesh | Sequence[Mesh] | RayScene,
    origins,
    directions,
    renderer: Renderer | None = None,
    **options,
) -> Hits:
    """The nearest hits of rays on a mesh, several meshes, or a built ``RayScene``.

    Builds the BVH (unless given a RayScene) and calls ``RayScene.intersect``; options:
    ``t_min``, ``t_max``, ``precise``; ``renderer`` (whose tuning threads a new RayScene's
    big batches; None: the default renderer). To cast many batches against the same meshes,
    build a ``RayScene`` once.
    """
    scene = meshes if isinstance(meshes, RayScene) else RayScene(meshes, renderer)
    return scene.intersect(origins, directions, **options)


class _Rays:
    """Checked rays, flattened: o (n, 3), unit directions ``unit(rows)`` (k, 3), t0 and t1
    (n,) float64, and the broadcast leading shape S."""

    def __init__(self, origins, directions, t_min, t_max) -> None:
        o = _finite(origins, "origins")
        d = _finite(directions, "directions")
        try:
            o, d = np.broadcast_arrays(o, d)
        except ValueError:
            raise MeshlightError(
                f"raycast: origins {o.shape} and directions {d.shape} do not broadcast together"
            ) from None
        self.shape = o.shape[:-1]
        self.o = o.reshape(-1, 3)
        d = d.reshape(-1, 3)
        self.n = len(d)
        with np.errstate(over="ignore", under="ignore"):
            length = np.sqrt(_squared_length(d))
        odd = ~(length > 0) | ~np.isfinite(length)
        if odd.any():  # squares under- or overflow: those rows scaled by powers of two first
            d, length = _rescaled(d, length, odd)
        if self.n and not length.min() > 0:
            raise MeshlightError(
                f"raycast: directions{_at(int(np.argmin(length)), self.shape)} has zero length; "
                "every ray needs a non-zero direction"
            )
        self._d, self._length = d, length
        self.t0 = _limit(t_min, "t_min", self.shape)
        self.t1 = _limit(t_max, "t_max", self.shape)
        if np.any(self.t0 < 0):
            raise MeshlightError("raycast: t_min must be >= 0 (rays start at their origin)")
        if np.any(self.t1 < self.t0):
            raise MeshlightError("raycast: t_max must be >= t_min for every ray")
        endless = np.isinf(self.t0)
        if endless.any():  # no distance is >= inf: such a ray hits nothing (a negative length)
            self.t0 = np.where(endless, 0.0, self.t0)
            self.t1 = np.where(endless, -1.0, self.t1)
        self._shifted = bool(np.any(self.t0))

    def unit(self, rows) -> np.ndarray:
        """The unit directions of rays ``rows`` (a slice or indices): normalised here, in
        the chunk that needs them (on its thread), not all at once."""
        return self._d[rows] / self._length[rows, None]

    def float32(self, sl: slice, exponent: int = 0, box=None):
        """Embree's rays for rows sl: origins moved forward to the start of each ray, unit
        directions and the remaining length, float32 (k, 3), (k, 3), (k,), origins and
        lengths times 2^exponent (the scene's ``_exponent``); the starts (k,) float64 (the
        distances Embree's count from); and None, or for rays moved as below (rows (k,)
        bool, origins (k, 3) float64 where they start, unscaled).

        A ray starts at t_min, or where it comes within one scene size of the scene's box
        ``box`` (``_box``; None: no box) when its origin lies more than ``FAR_ORIGIN``
        scene sizes away from it (``_approach``): in float32, a unit mesh seen from 1e8
        away was hit on the wrong face and from 1e20 not at all. A ray that misses the box
        from so far gets a negative length: no hit for Embree's nearest-hit query, but
        "occluded" for its any-hit one (``RayScene.occluded`` masks those out)."""
        o, d, t0 = self.o[sl], self.unit(sl), self.t0[sl]
        far = self.t1[sl] - t0
        start = t0
        approach = None if box is None else _approach(o, d, t0, box)
        moved = None
        if approach is not None:
            o, start, miss, rows = approach
            moved = (rows, o)
            far = self.t1[sl] - start
            far[miss] = -1.0
        elif self._shifted:
            o = o + d * t0[:, None]
        if exponent:
            o, far = np.ldexp(o, exponent), np.ldexp(far, exponent)
        far = far.astype(np.float32)
        d32 = np.ascontiguousarray(d, np.float32)  # rows of 3 from any layout
        if len(o) > 1 and o.strides[0] == 0:  # one origin for all (a camera's): one row,
            o32 = np.broadcast_to(o[:1].astype(np.float32), o.shape)  # read k times
            return o32, d32, far, start, moved
        return np.ascontiguousarray(o, np.float32), d32, far, start, moved


FAR_ORIGIN = 64.0
"""Rays from origins farther than this many scene sizes from the scene's box start near it."""


def _box(vertices: np.ndarray | None):
    """(lo (3,), hi (3,), size) of the scene's vertices (k, 3) (all of them: a vertex no
    face uses only widens the box; ``shadowmap.bounds``), size its largest extent (at least
    the smallest normal float), or None for a scene of no faces."""
    if vertices is None or not len(vertices):
        return None
    from .shadowmap import bounds  # (the rasterizer's modules: loaded with a scene's box)

    lo, hi = bounds(vertices)
    return lo, hi, max(float((hi - lo).max()), np.finfo(float).tiny)


def _approach(o: np.ndarray, d: np.ndarray, t0: np.ndarray, box):
    """None, unless some of the rays o + t d (k, 3 each, d unit) from t0 (k,) start more
    than ``FAR_ORIGIN`` scene sizes outside ``box`` along some axis; then (origins (k, 3),
    starts (k,), miss (k,) bool, far (k,) bool): every ray's start point and distance, for
    the ``far`` rays where they enter the box widened by one scene size (a slab test in
    float64; t0 if greater), and ``miss`` where they never reach it (their origins are the
    box's corner then). Which rays are far depends on each ray alone, not on the batch.

    On the face of the widened box that a far ray enters through, its start point takes
    the face's coordinate itself: computed as o + t d it cancels (1e20 - 1e20), which put
    the start inside the scene. (The other two are o + t d: as exact as the ray's own
    direction defines its line there.)"""
    lo, hi, size = box
    reach = FAR_ORIGIN * size
    low, high = lo - reach, hi + reach
    # (the whole chunk against the widened box by reductions first, every axis within the
    # tightest of its bounds, then axis by axis: rays from near the scene, all of a
    # render's, skip the per-ray test; columns, as an (n, 3) reduction along axis 0 is slow)
    one = o[:1] if len(o) > 1 and o.strides[0] == 0 else o  # (one origin for all: a camera's)
    if o.size == 0 or (one.min() >= low.max() and one.max() <= high.min()):
        return None
    columns = [one[:, i] for i in range(3)]
    if all(c.min() >= low[i] and c.max() <= high[i] for i, c in enumerate(columns)):
        return None
    away = np.zeros(len(one), dtype=bool)
    for i, c in enumerate(columns):
        away |= c < low[i]
        away |= c > high[i]
    away = np.broadcast_to(away, len(o)) if len(one) < len(o) else away
    rows = np.flatnonzero(away)
    if not len(rows):
        return None
    t0 = np.broadcast_to(t0, len(o))
    start = np.array(t0, dtype=np.float64)
    q, v, t = o[rows], d[rows], t0[rows]
    wide = (lo - size, hi + size)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a, b = (wide[0] - q) / v, (wide[1] - q) / v  # (a 0 component: +-inf, or NaN)
        near = np.fmin(a, b)
        enter = np.fmax.reduce(near, axis=1)
        leave = np.fmin.reduce(np.fmax(a, b), axis=1)
        gone = ~(enter <= leave) | ~(leave >= t)
        late = t >= enter  # (a t_min past the box's face: the ray starts there)
        at = np.where(late | gone, t, enter)
        p = q + v * at[:, None]
    face = np.argmax(np.where(np.isnan(near), -np.inf, near), axis=1)
    k = np.flatnonzero(~late & ~gone)
    p[k, face[k]] = np.where(v[k, face[k]] > 0.0, wide[0][face[k]], wide[1][face[k]])
    p[gone] = lo
    start[rows] = at
    out = o + d * t0[:, None] if np.any(t0) else np.array(o)
    out[rows] = p
    miss = np.zeros(len(o), dtype=bool)
    miss[rows] = gone
    return out, start, miss, np.array(away)


def _exponent(meshes) -> int:
    """0, or k such that the meshes times 2^k reach 0.5 to 1 from the origin when they reach
    beyond ``_SCALE_BOUND`` or not as far as its inverse. Embree's float32 intersection
    failed outside about 2^-45 .. 2^42 (hits at an infinite distance, or of the wrong face;
    its products of three coordinates leave float32) and gave the bits of a unit-sized
    scene's hits, scaled, within it: scaled by a power of two, a scene has them everywhere
    (until float32 cannot hold its coordinates' ratios)."""
    extent = max((float(np.abs(m.vertices).max()) for m in meshes if m.n_faces), default=0.0)
    if extent == 0.0 or 1.0 / _SCALE_BOUND <= extent <= _SCALE_BOUND:
        return 0
    return -int(np.frexp(extent)[1])


_SCALE_BOUND = 2.0**24  # within it (and its inverse) a scene is traced as it is


def _squared_length(d: np.ndarray) -> np.ndarray:
    """(x^2 + z^2) + y^2 (n,) of the rows of d (n, 3): the order (and bits) in which
    ``np.einsum("ij,ij->i", d, d)`` sums a C-contiguous d, written out per column so that
    the lengths (and so every hit) are the same for rows in any memory layout (einsum sums
    a column-major d in another order)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    out = x * x
    out += z * z
    out += y * y
    return out


def _rescaled(d: np.ndarray, length: np.ndarray, rows: np.ndarray):
    """(d, length) with the rows ``rows`` of d (n, 3) divided by the power of two nearest
    their largest component (exact: the same directions) and their lengths computed again:
    a direction of 1e-300 or 1e300, whose square under- or overflows, has a unit direction
    too. Rows of zeros stay zero."""
    d = d.copy()  # (d may be a broadcast view of one direction)
    big = np.abs(d[rows]).max(axis=1)
    exponent = np.frexp(np.where(big > 0, big, 1.0))[1]
    d[rows] = np.ldexp(d[rows], -exponent[:, None])
    length = length.copy()
    length[rows] = np.sqrt(_squared_length(d[rows]))
    return d, length


def _finite(a, what: str) -> np.ndarray:
    """a as float64 (..., 3), or a MeshlightError naming the first non-finite row."""
    got = ""
    try:
        x = np.asarray(a)
        if x.dtype.kind not in "iufO":
            got = f", got dtype {x.dtype}"
        x = as_array(x, integer=False, what=what).reshape(x.shape)
    except (TypeError, ValueError, MeshlightError):
        raise MeshlightError(
            f"raycast: {what} must be real numbers of shape (..., 3){got}"
        ) from None
    if x.ndim == 0 or x.shape[-1] != 3:
        raise MeshlightError(f"raycast: {what} must have shape (..., 3), got {x.shape}")
    if not np.isfinite(x).all():
        bad = ~np.isfinite(x).all(axis=-1)
        first = np.unravel_index(int(np.argmax(bad)), bad.shape)
        index = "".join(f"[{i}]" for i in first)
        raise MeshlightError(
            f"raycast: {what}{index} is NaN or infinite ({x[first].tolist()}; "
            f"{int(bad.sum())} such row(s)); every ray needs a finite {what[:-1]}"
        )
    return x


def _limit(t, what: str, shape) -> np.ndarray:
    try:
        x = as_array(t, integer=False, what=what).reshape(np.shape(t))
    except (TypeError, ValueError, MeshlightError):
        raise MeshlightError(
            f"raycast: {what} must be a distance or an array of them, got {t!r}"
        ) from None
    try:
        x = np.broadcast_to(x, shape).reshape(-1)
    except ValueError:
        raise MeshlightError(
            f"raycast: {what} of shape {np.shape(t)} does not broadcast to the rays' {shape}"
        ) from None
    if np.isnan(x).any():
        raise MeshlightError(f"raycast: {what} contains NaN")
    return x


def _at(flat: int, shape) -> str:
    return "".join(f"[{i}]" for i in np.unravel_index(flat, shape)) if shape else ""


def _face_planes(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 12) float64 per face: normal n = (b - a) x (c - a) (3), n . a (1), and the dual
    vectors g1, g2 (3 each) with offsets g1 . a, g2 . a (1 each), so that a point p of the
    plane has barycentric weights w1 = g1 . p - g1 . a, w2 = g2 . p - g2 . a (b's and c's)."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    n = np.cross(e1, e2)
    nn = np.einsum("ij,ij->i", n, n)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):  # zero-area faces: NaN rows
        g1 = np.cross(e2, n) / nn
        g2 = np.cross(n, e1) / nn
    out = np.empty((len(F), 12))
    out[:, 0:3] = n
    out[:, 3] = np.einsum("ij,ij->i", n, a)
    out[:, 4:7] = g1
    out[:, 7] = np.einsum("ij,ij->i", g1, a)
    out[:, 8:11] = g2
    out[:, 11] = np.einsum("ij,ij->i", g2, a)
    return out


def _refine(planes: np.ndarray, o: np.ndarray, d: np.ndarray):
    """Distance (k,) and barycentric weights (k, 3) of rays o + t d (k, 3; d unit) on the
    planes (k, 12) of their faces (``_face_planes``), in float64. The inside test is Embree's
    (it chose the face); NaN/inf t where the ray runs parallel to the plane."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (planes[:, 3] - np.einsum("ij,ij->i", planes[:, 0:3], o)) / np.einsum(
            "ij,ij->i", planes[:, 0:3], d
        )
    p = o + d * t[:, None]
    w = np.empty((len(t), 3))
    w[:, 1] = np.einsum("ij,ij->i", planes[:, 4:7], p) - planes[:, 7]
    w[:, 2] = np.einsum("ij,ij->i", planes[:, 8:11], p) - planes[:, 11]
    w[:, 0] = 1.0 - w[:, 1] - w[:, 2]
    return t, w
