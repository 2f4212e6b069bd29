"""A world: the objects of a scene, each a prepared mesh placed by its model matrix.

Every renderer that sees more than one object (the rasterizer, the ray tracer, shadow maps,
the Mesa and Mitsuba replays) takes a ``World``. Conventions, as OpenGL's fixed function:

- ``WorldObject.model`` (4, 4) maps object coordinates to world coordinates (column vectors:
  world = model @ [x, y, z, 1]); the scene's camera view then maps world to eye space, so
  OpenGL's modelview matrix is ``view @ model``.
- Normals transform by the inverse transpose of the model's upper 3 x 3 and are made unit
  again (a non-uniform scale bends them; GL_NORMALIZE does the same).
- Faces keep their corner order: a model with a negative determinant (a mirror) turns its
  faces' winding on screen, so, as in OpenGL with ``glFrontFace(GL_CCW)``, their outsides
  become back faces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import MeshlightError
from ..mesh import Mesh, as_mesh, is_mesh
from ..scene import Material
from ..transforms import singular
from .materials import IdentityMemo
from .raycast import RayScene

IDENTITY = np.eye(4)
IDENTITY.flags.writeable = False  # (every object placed as it is shares it)
_ZERO = bytes(8)  # an int64 0, read-only (the object rows of a world of one object)


def _model_matrix(model, name: str) -> np.ndarray:
    if model is IDENTITY:
        return IDENTITY
    m = np.asarray(model, dtype=np.float64)
    if m.shape != (4, 4):
        raise MeshlightError(f"{name}: the model matrix must be 4 x 4, got shape {m.shape}")
    if not np.isfinite(m).all():
        raise MeshlightError(f"{name}: the model matrix has NaN or infinite entries")
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise MeshlightError(f"{name}: the model matrix must be affine (last row 0 0 0 1)")
    if singular(m):
        raise MeshlightError(
            f"{name}: the model matrix is singular (a zero scale?); every axis needs a "
            "nonzero scale"
        )
    return m


@dataclass(frozen=True, eq=False)
class WorldObject:
    """One object: a prepared ``mesh`` (object coordinates, with normals), its ``model``
    matrix (4, 4) object -> world, its front ``material`` (None: the scene's
    ``[material]``) and ``back_material`` (None: the front one, as GL_FRONT_AND_BACK), and
    a ``name`` for messages (default: the mesh's).

    The object keeps ``mesh.frozen()``: the mesh itself when its arrays are read-only (a
    prepared mesh's), else a copy of them, read-only. A world remembers what it builds of
    its objects (``world_mesh``, ``World.merged``, ``World.ray_scene``), so it is a snapshot:
    arrays changed after it was made would otherwise render stale; to show a changed mesh,
    make a new object of it. ``snapshot=False`` keeps the mesh as it is, for a world that
    lives for one frame (``render``'s of a mesh: a copy of a million faces' arrays was a
    tenth of the frame)."""

    mesh: Mesh
    model: np.ndarray = field(default_factory=lambda: IDENTITY)
    material: Material | None = None
    back_material: Material | None = None
    name: str = ""
    snapshot: bool = field(default=True, repr=False)

    def __post_init__(self) -> None:
        if not is_mesh(self.mesh):
            raise MeshlightError(
                "WorldObject.mesh must be a meshlight Mesh or a trimesh.Trimesh, got "
                f"{type(self.mesh).__name__}"
            )
        mesh = as_mesh(self.mesh)
        object.__setattr__(self, "mesh", mesh.frozen() if self.snapshot else mesh)
        if not self.name:
            object.__setattr__(self, "name", self.mesh.name)
        object.__setattr__(self, "model", _model_matrix(self.model, self.name))
        for key in ("material", "back_material"):
            value = getattr(self, key)
            if value is not None and not isinstance(value, Material):
                raise MeshlightError(
                    f"{self.name}: {key} must be a scene Material, got {type(value).__name__}"
                )

    @property
    def is_identity(self) -> bool:
        """Whether the model is the identity (the object is placed as it is)."""
        return self.model is IDENTITY or bool(np.array_equal(self.model, IDENTITY))

    @cached_property
    def normal_matrix(self) -> np.ndarray:
        """(3, 3) the inverse transpose of the model's upper 3 x 3 (normals' transform)."""
        return np.linalg.inv(self.model[:3, :3]).T

    @cached_property
    def world_mesh(self) -> Mesh:
        """The mesh in world coordinates: positions by the model, unit normals by its
        inverse transpose. The identity returns the mesh itself (bit for bit); any other
        model drops the mesh's exact ``surface`` (it describes object coordinates)."""
        if self.is_identity:
            return self.mesh
        m = self.mesh
        V = m.vertices @ self.model[:3, :3].T + self.model[:3, 3]
        N = None
        if m.normals is not None:
            N = m.normals @ self.normal_matrix.T
            N /= np.linalg.norm(N, axis=1, keepdims=True)
        return Mesh(V, m.faces, N, m.normal_faces, name=m.name, colors=m.colors)


def material_palettes(
    own: Sequence[tuple[Material | None, Material | None]],
    material: Material,
    back_material: Material | None = None,
) -> tuple[tuple[Material, ...], tuple[Material, ...]]:
    """(front, back) materials of objects whose own (front, back) materials are ``own``
    (None where an object has none), one row per object.

    Front: an object's own material, else ``material`` (the scene's ``[material]``).
    Back: an object's own back material; else its own front one, when it has one (as
    glMaterial(GL_FRONT_AND_BACK) sets both); else ``back_material`` (the scene's
    ``[back_material]``), else ``material``."""
    front = tuple(f or material for f, _ in own)
    scene_back = back_material or material
    back = tuple(b or f or scene_back for f, b in own)
    return front, back


@dataclass(frozen=True)
class MergedWorld:
    """All objects' world meshes as one: ``mesh`` (vertices, faces, per-corner normals
    when any object has them), ``face_object`` (m,) int64 the object index of every face
    (read-only: of a world of one object, a view of a single 0), ``face_offset`` (k + 1,)
    int64 where each object's faces start, ``vertex_object`` (n,) int64 the object of every
    vertex (likewise; objects share no vertex, so a face's corners are its object's)."""

    mesh: Mesh
    face_object: np.ndarray
    face_offset: np.ndarray
    vertex_object: np.ndarray


@dataclass(frozen=True, eq=False)
class World:
    """The objects of a scene, in drawing order (``World.of(mesh)``: one object)."""

    objects: tuple[WorldObject, ...]
    _palettes: IdentityMemo = field(default_factory=IdentityMemo, init=False, repr=False)

    def __post_init__(self) -> None:
        objects = tuple(self.objects)
        if not objects:
            raise MeshlightError("a world needs at least one object")
        for i, o in enumerate(objects):
            if not isinstance(o, WorldObject):
                raise MeshlightError(f"objects[{i}] is a {type(o).__name__}, not a WorldObject")
        object.__setattr__(self, "objects", objects)

    @classmethod
    def of(cls, meshes: Mesh | Sequence[Mesh], snapshot: bool = True) -> World:
        """Meshes placed where they are, with the scene's material (snapshot: as
        ``WorldObject``'s)."""
        meshes = (meshes,) if is_mesh(meshes) else tuple(meshes)
        return cls(tuple(WorldObject(m, snapshot=snapshot) for m in meshes))

    def palettes(
        self, material: Material, back_material: Material | None = None
    ) -> tuple[tuple[Material, ...], tuple[Material, ...]]:
        """(front, back) materials, one row per object (rows of ``merged.face_object``):
        ``material_palettes`` of the objects' own materials. The same tuples again for a
        ``material`` and ``back_material`` given before (the very objects, kept by an
        ``IdentityMemo``): a world rendered frame after frame hands the shaders the same
        palettes, which their caches find by identity."""
        palettes = self._palettes.get(material, back_material)
        if palettes is None:
            own = [(o.material, o.back_material) for o in self.objects]
            palettes = material_palettes(own, material, back_material)
            self._palettes.put(material, back_material, palettes)
        return palettes

    @property
    def world_meshes(self) -> tuple[Mesh, ...]:
        """Every object's ``world_mesh``, in order."""
        return tuple(o.world_mesh for o in self.objects)

    @cached_property
    def ray_scene(self) -> RayScene:
        """The world meshes in one Embree BVH (``raycast.RayScene``, object i = object i),
        built on first use and kept: every frame ray-traced of this world reuses it."""
        return RayScene(self.world_meshes)

    @cached_property
    def merged(self) -> MergedWorld:
        """One mesh of all objects in world coordinates (see ``MergedWorld``)."""
        meshes = self.world_meshes
        if len(meshes) == 1:
            m = meshes[0]
            # (every face and vertex object 0: read-only arrays of stride 0 over one zero,
            # not m zeros; made directly, 2.6 us instead of broadcast_to's 8.8 each: every
            # frame of one mesh makes them)
            faces, vertices = (
                np.ndarray((n,), np.int64, _ZERO, strides=(0,)) for n in (m.n_faces, m.n_vertices)
            )
            return MergedWorld(m, faces, np.array([0, m.n_faces], np.int64), vertices)
        counts = np.array([m.n_faces for m in meshes], dtype=np.int64)
        face_offset = np.concatenate([[0], np.cumsum(counts)])
        vertex_counts = [m.n_vertices for m in meshes]
        vertex_offset = np.cumsum([0] + vertex_counts)[:-1]
        V = np.concatenate([m.vertices for m in meshes])
        F = np.concatenate([m.faces + k for m, k in zip(meshes, vertex_offset, strict=True)])
        N = NF = None
        if all(m.normals is not None for m in meshes):
            N = np.concatenate([m.normals for m in meshes])
            normal_offset = np.cumsum([0] + [len(m.normals) for m in meshes])[:-1]
            if any(m.normal_faces is not None for m in meshes):
                NF = np.concatenate(
                    [
                        m.corner_normal_index() + k
                        for m, k in zip(meshes, normal_offset, strict=True)
                    ]
                )
        C = None  # vertex colours when every object has them
        if all(m.colors is not None for m in meshes):
            C = np.concatenate([m.colors for m in meshes])
        for a in (V, F, N, NF, C):  # (the world's own new arrays: frozen in place, not
            if a is not None:  # copied again by Mesh.frozen, and checked once)
                a.flags.writeable = False
        mesh = Mesh(V, F, N, NF, name="world", colors=C).frozen()
        objects = np.arange(len(meshes))
        rows = (np.repeat(objects, counts), face_offset, np.repeat(objects, vertex_counts))
        for a in rows:  # (read-only: frozen rows are checked once, not every frame)
            a.flags.writeable = False
        return MergedWorld(mesh, *rows)
