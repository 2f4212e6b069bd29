"""Replay a scene through real OpenGL: Mesa's OSMesa (llvmpipe) in software.

This is the reference the NumPy rasterizer is tested against. The scene's state maps one to
one onto OpenGL's: glLight, glMaterial, glLightModel, glFog, gluLookAt, gluPerspective.

Which OpenGL path draws which scene (the choices, and why they agree with meshlight):
- Gouraud, perspective interpolation: the fixed-function pipeline (GL_LIGHTING, GL_SMOOTH).
- Flat from the provoking vertex (``render.flat_source = "provoking"``): GL_FLAT itself,
  the mesh's own normals, the default GL_LAST_VERTEX_CONVENTION (the vertex shader's
  colours as GLSL 1.30 ``flat`` varyings with reflection = "phong").
- Flat from the centroid: every face gets its own three vertices carrying the face's
  geometric normal. With directional lights and an infinite viewer the fixed function
  lights all three corners alike, so GL_FLAT's provoking-vertex colour is meshlight's face
  colour. With a point or spot light or a local viewer, lighting the corners is not
  lighting the centroid, so a GLSL shader lights the face centroid (passed as a per-vertex
  attribute equal on all three corners) with the face normal: flat then agrees in every
  case.
- reflection = "phong" (mirror vector r . v) is not in the fixed function: Gouraud scenes
  with it light the vertices in a GLSL vertex shader, flat ones use the centroid shader.
- Phong: a GLSL 1.20 shader that evaluates the fixed-function equation of gl-lighting.md
  per fragment from the built-in gl_LightSource / gl_FrontMaterial / gl_BackMaterial /
  gl_LightModel state (set by the same glLight / glMaterial calls), with interpolated
  eye-space normal (renormalised) and position, two-sided lighting through gl_FrontFacing
  (the negated normal and gl_BackMaterial), both reflection models, and fog per fragment
  from |z_eye|.
- Colour control: GL_LIGHT_MODEL_COLOR_CONTROL as the scene says; the shaders keep the
  specular sum apart as a secondary colour (clamped, interpolated apart, added per
  fragment) under GL_SEPARATE_SPECULAR_COLOR.
- Vertex colours (``[color_material]``): glColorPointer (RGB, so alpha stays 1, the
  coverage) with glColorMaterial(face, mode) and GL_COLOR_MATERIAL; the shaders put
  gl_Color (interpolated, for Phong) in place of that material term on those sides; flat
  from the centroid gives each face the mean of its corners' colours.
- Materials: glMaterial(GL_FRONT_AND_BACK) with the scene's material, or GL_FRONT and
  GL_BACK apart when the scene has a ``back_material``; per object in a ``World``.
- interpolation = "screen": the fixed function is perspective-correct only, so these scenes
  use the same shaders compiled as GLSL 1.30 with ``noperspective`` varyings (Gouraud
  lights the vertices in the vertex shader and interpolates the colours screen-linearly;
  Phong interpolates normal and position screen-linearly). The fog distance |z_eye| stays
  perspective-correct (the true distance of the surface point, as meshlight's fog).
- Fog: fixed-function fog uses GL_FRAGMENT_DEPTH as the fog coordinate source, for which
  Mesa takes |z_eye| (its default "eye plane absolute" distance) and evaluates the fog
  factor per fragment; GL_FOG_HINT is GL_NICEST. The shaders compute the same from the
  interpolated |z_eye|.
- Coverage: the material's diffuse alpha is forced to 1 and the framebuffer is cleared with
  alpha 0, so the alpha channel is the coverage mask (meshlight ignores colour alpha).
- Supersampling: OpenGL draws at (samples * width, samples * height) and the 8-bit result
  is box-filtered down, s x s samples per pixel.
- Drawing: float32 vertex arrays in VBOs; glDrawElements with the faces as indices when the
  mesh has per-vertex normals, glDrawArrays over unshared vertices (three per face) for
  per-corner normals (``mesh.normal_faces``) and for flat shading.
- Culling: GL_CULL_FACE (back faces, counter-clockwise front) when
  ``render.cull_backfaces`` and not ``light_model.two_side``.
- Objects (a ``World``): each object is drawn from its own buffers in object coordinates
  with its own modelview, view @ model (glPushMatrix, glMultMatrix, glPopMatrix), and its
  materials (``World.palettes``: glMaterial GL_FRONT and GL_BACK, or GL_FRONT_AND_BACK when
  they are one). GL_NORMALIZE is on when a model is not the identity (a scale changes the
  normals' lengths; OpenGL transforms them by the inverse transpose, as meshlight).

Image rows: glReadPixels returns the bottom row first; the one flip to meshlight's
row-0-at-the-top convention happens in ``OpenGLRenderer.draw``.

OpenGL is imported lazily (importing this module does not load it), with
PYOPENGL_PLATFORM=osmesa set first.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import os
import sys
from types import SimpleNamespace

import numpy as np

from ..errors import MeshlightError
from ..extras import require
from ..mesh import as_mesh
from .image import Image
from .world import World

INSTALL_HINT = (
    "install Mesa's off-screen OpenGL and PyOpenGL: "
    "apt-get install libosmesa6 libglu1-mesa, pip install 'meshlight[gl]'"
)

_FOG_MODES = {"linear": 1, "exp": 2, "exp2": 3}

REQUIRE_ENV = "MESHLIGHT_REQUIRE_OSMESA"


def opengl_required() -> bool:
    """Whether this machine must have OSMesa: ``MESHLIGHT_REQUIRE_OSMESA`` set to anything
    but "" or "0" (CI sets 1). Tests that need OpenGL then fail instead of skipping."""
    return os.environ.get(REQUIRE_ENV, "").strip() not in ("", "0")


def _import_gl() -> SimpleNamespace:
    """The PyOpenGL modules GL, GLU, osmesa, imported with the OSMesa platform."""
    loaded = sys.modules.get("OpenGL")
    if loaded is None:
        os.environ["PYOPENGL_PLATFORM"] = "osmesa"
    elif os.environ.get("PYOPENGL_PLATFORM") != "osmesa":
        raise MeshlightError(
            "PyOpenGL was imported before meshlight's OpenGL replay with platform "
            f"{os.environ.get('PYOPENGL_PLATFORM')!r}; set PYOPENGL_PLATFORM=osmesa "
            "before importing OpenGL"
        )
    require("OpenGL", "the OpenGL replay (Mesa's OSMesa)")
    from OpenGL import GL, GLU, osmesa

    return SimpleNamespace(GL=GL, GLU=GLU, osmesa=osmesa)


@functools.cache
def opengl_available() -> tuple[bool, str]:
    """Whether Mesa's OSMesa can be used here: (True, renderer string) or (False, why).

    ``why`` names what failed and what to install.
    """
    try:
        gl = _import_gl()
        ctx = gl.osmesa.OSMesaCreateContextExt(gl.osmesa.OSMESA_RGBA, 24, 0, 0, None)
        if not ctx:
            return False, f"OSMesaCreateContextExt failed; {INSTALL_HINT}"
        buf = (ctypes.c_ubyte * 4)()
        try:
            if not gl.osmesa.OSMesaMakeCurrent(ctx, buf, gl.GL.GL_UNSIGNED_BYTE, 1, 1):
                return False, f"OSMesaMakeCurrent failed; {INSTALL_HINT}"
            version = gl.GL.glGetString(gl.GL.GL_VERSION).decode()
            renderer = gl.GL.glGetString(gl.GL.GL_RENDERER).decode()
        finally:
            gl.osmesa.OSMesaDestroyContext(ctx)
    except Exception as exc:  # any failure to load or start OpenGL means "not available"
        return False, f"OSMesa OpenGL is not usable ({type(exc).__name__}: {exc}); {INSTALL_HINT}"
    return True, f"{renderer}, OpenGL {version}"


# ---------------------------------------------------------------------------------------------
# GLSL: the fixed-function equation of gl-lighting.md, for the vertex and the fragment stage.

_LIGHTING_GLSL = """
#ifndef LIGHT_VISIBILITY
#define LIGHT_VISIBILITY(i) 1.0
#endif
float safe_pow(float x, float e) { return e == 0.0 ? 1.0 : (x > 0.0 ? pow(x, e) : 0.0); }

// colour of eye-space point p with unit eye-space normal n, in the front material or (back)
// the back one
// (SEPARATE: the specular sum left out and returned clamped in secondary, as
// GL_SEPARATE_SPECULAR_COLOR; else secondary is 0)
// (CM_MODE != 0: GL_COLOR_MATERIAL, the vertex colour col in place of that term on the
// sides CM_FRONT / CM_BACK)
vec3 light_point(vec3 p, vec3 n, bool back, vec3 col, out vec3 secondary) {
    gl_MaterialParameters m = back ? gl_BackMaterial : gl_FrontMaterial;
    bool cm = CM_MODE != 0 && (back ? CM_BACK : CM_FRONT);
    if (cm && (CM_MODE == 1 || CM_MODE == 3)) m.ambient = vec4(col, 1.0);
    if (cm && (CM_MODE == 2 || CM_MODE == 3)) m.diffuse = vec4(col, 1.0);
    if (cm && CM_MODE == 4) m.specular = vec4(col, 1.0);
    if (cm && CM_MODE == 5) m.emission = vec4(col, 1.0);
    vec3 c = m.emission.rgb + m.ambient.rgb * gl_LightModel.ambient.rgb;
    vec3 s = vec3(0.0);
    vec3 v = LOCAL_VIEWER ? normalize(-p) : vec3(0.0, 0.0, 1.0);
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        vec4 lp = gl_LightSource[i].position;
        vec3 l;
        float att = 1.0;
        if (lp.w != 0.0) {
            vec3 d = lp.xyz / lp.w - p;
            float dist = length(d);
            l = d / dist;
            att = 1.0 / (gl_LightSource[i].constantAttenuation
                         + gl_LightSource[i].linearAttenuation * dist
                         + gl_LightSource[i].quadraticAttenuation * dist * dist);
        } else {
            l = normalize(lp.xyz);
        }
        float spot = 1.0;
        if (gl_LightSource[i].spotCutoff != 180.0) {
            float cs = dot(-l, normalize(gl_LightSource[i].spotDirection));
            spot = cs >= gl_LightSource[i].spotCosCutoff
                 ? safe_pow(cs, gl_LightSource[i].spotExponent) : 0.0;
        }
        vec3 term = m.ambient.rgb * gl_LightSource[i].ambient.rgb;
        vec3 spec = vec3(0.0);
        float nl = dot(n, l);
        if (nl > 0.0) {  // LIGHT_VISIBILITY: 1, or the shadow replay's per-light factor
            term += LIGHT_VISIBILITY(i) * nl * m.diffuse.rgb * gl_LightSource[i].diffuse.rgb;
            float base = MIRROR ? dot(2.0 * nl * n - l, v) : dot(n, normalize(l + v));
            spec = LIGHT_VISIBILITY(i) * safe_pow(max(base, 0.0), m.shininess)
                   * m.specular.rgb * gl_LightSource[i].specular.rgb;
        }
        c += att * spot * (SEPARATE ? term : term + spec);
        s += att * spot * spec;
    }
    secondary = SEPARATE ? clamp(s, 0.0, 1.0) : vec3(0.0);
    return clamp(c, 0.0, 1.0);
}

vec3 apply_fog(vec3 c, float z) {
    float f = 1.0;
    if (FOG_MODE == 1) f = (gl_Fog.end - z) / (gl_Fog.end - gl_Fog.start);
    if (FOG_MODE == 2) f = exp(-gl_Fog.density * z);
    if (FOG_MODE == 3) f = exp(-(gl_Fog.density * z) * (gl_Fog.density * z));
    f = clamp(f, 0.0, 1.0);
    return f * c + (1.0 - f) * gl_Fog.color.rgb;
}
"""

# Per-vertex lighting (flat at the centroid, or Gouraud with screen-linear colours).
_VERTEX_LIT_VS = """
ATTRIBUTE vec3 face_centroid;
VARYING_OUT vec3 front_color;
VARYING_OUT vec3 back_color;
VARYING_OUT vec3 front_secondary;
VARYING_OUT vec3 back_secondary;
FOG_OUT float fog_z;
void main() {
    vec4 pv = gl_ModelViewMatrix * gl_Vertex;
    vec3 p = AT_CENTROID ? (gl_ModelViewMatrix * vec4(face_centroid, 1.0)).xyz : pv.xyz;
    vec3 n = normalize(gl_NormalMatrix * gl_Normal);
    front_color = light_point(p, n, false, gl_Color.rgb, front_secondary);
    back_color = front_color;
    back_secondary = front_secondary;
    if (TWO_SIDE) back_color = light_point(p, -n, true, gl_Color.rgb, back_secondary);
    fog_z = abs(pv.z);
    gl_Position = ftransform();
}
"""

_VERTEX_LIT_FS = """
VARYING_IN vec3 front_color;
VARYING_IN vec3 back_color;
VARYING_IN vec3 front_secondary;
VARYING_IN vec3 back_secondary;
FOG_IN float fog_z;
void main() {
    vec3 c = gl_FrontFacing ? front_color : back_color;
    c = clamp(c + (gl_FrontFacing ? front_secondary : back_secondary), 0.0, 1.0);
    gl_FragColor = vec4(apply_fog(c, fog_z), 1.0);
}
"""

# Per-fragment lighting (Phong shading).
_PHONG_VS = """
VARYING_OUT vec3 normal_eye;
VARYING_OUT vec3 point_eye;
VARYING_OUT vec3 vertex_color;
FOG_OUT float fog_z;
void main() {
    point_eye = (gl_ModelViewMatrix * gl_Vertex).xyz;
    vertex_color = gl_Color.rgb;
    fog_z = abs(point_eye.z);
    normal_eye = gl_NormalMatrix * gl_Normal;
    gl_Position = ftransform();
}
"""

_PHONG_FS = """
VARYING_IN vec3 normal_eye;
VARYING_IN vec3 point_eye;
VARYING_IN vec3 vertex_color;
FOG_IN float fog_z;
void main() {
    vec3 n = normalize(normal_eye);
    bool back = TWO_SIDE && !gl_FrontFacing;
    if (back) n = -n;
    vec3 secondary;
    vec3 c = light_point(point_eye, n, back, vertex_color, secondary);
    c = clamp(c + secondary, 0.0, 1.0);
    gl_FragColor = vec4(apply_fog(c, fog_z), 1.0);
}
"""


def _glsl_header(stage: str, screen: bool, defines: dict[str, str], flat: bool = False) -> str:
    if flat:  # the provoking vertex's colours (GLSL 1.30 "flat"; the last vertex, as GL_FLAT)
        lines = ["#version 130"]
        out_q, in_q, attr = "flat out", "flat in", "in"
        fog_out, fog_in = "smooth out", "smooth in"
    elif screen:  # noperspective needs GLSL 1.30 (compatibility profile keeps gl_LightSource)
        lines = ["#version 130"]
        out_q, in_q, attr = "noperspective out", "noperspective in", "in"
        fog_out, fog_in = "smooth out", "smooth in"
    else:
        lines = ["#version 120"]
        out_q, in_q, attr = "varying", "varying", "attribute"
        fog_out, fog_in = "varying", "varying"
    if stage == "vertex":
        lines += [f"#define ATTRIBUTE {attr}", f"#define VARYING_OUT {out_q}"]
        lines += [f"#define FOG_OUT {fog_out}"]
    else:
        lines += [f"#define VARYING_IN {in_q}", f"#define FOG_IN {fog_in}"]
    lines += [f"#define {k} {v}" for k, v in defines.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------


def link_program(GL, vs: str, fs: str) -> int:
    """A linked GLSL program of vertex and fragment sources (RuntimeError with the log)."""
    program = GL.glCreateProgram()
    for kind, source in ((GL.GL_VERTEX_SHADER, vs), (GL.GL_FRAGMENT_SHADER, fs)):
        shader = GL.glCreateShader(kind)
        GL.glShaderSource(shader, source)
        GL.glCompileShader(shader)
        if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
            log = GL.glGetShaderInfoLog(shader).decode(errors="replace")
            GL.glDeleteProgram(program)
            raise RuntimeError(f"GLSL compile error in the replay shader:\n{log}")
        GL.glAttachShader(program, shader)
        GL.glDeleteShader(shader)
    GL.glLinkProgram(program)
    if not GL.glGetProgramiv(program, GL.GL_LINK_STATUS):
        log = GL.glGetProgramInfoLog(program).decode(errors="replace")
        GL.glDeleteProgram(program)
        raise RuntimeError(f"GLSL link error in the replay shader:\n{log}")
    return program


def _face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Unit geometric normals (m, 3) of faces F over V; zero rows for zero-area faces."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    n = np.empty_like(e1)
    n[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    n[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    n[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _vertex_arrays(scene, mesh) -> dict[str, np.ndarray | None]:
    """float32 positions/normals (k, 3), optional centroids (k, 3) and colours (k, 3), uint32
    indices (or None)."""
    arrays = _geometry_arrays(scene, mesh)
    arrays["colors"] = None
    if scene.color_material is not None:  # glColorPointer: RGB (alpha 1 = coverage)
        if mesh.colors is None:
            raise MeshlightError(f"color_material: the mesh ({mesh.name}) has no vertex colours")
        C, F = mesh.colors[:, :3], mesh.faces
        if arrays["indices"] is not None:
            colors = C
        elif arrays["centroids"] is not None:  # flat from the centroid: the corners' mean
            colors = np.repeat(C[F].mean(axis=1), 3, axis=0)
        else:
            colors = C[F.reshape(-1)]
        arrays["colors"] = colors.astype(np.float32)
    return arrays


def _geometry_arrays(scene, mesh) -> dict[str, np.ndarray | None]:
    V, F = mesh.vertices, mesh.faces
    if scene.render.shading == "flat" and scene.render.flat_source == "centroid":
        corners = F.reshape(-1)
        normals = np.repeat(_face_normals(V, F), 3, axis=0)
        centroids = np.repeat(V[F].mean(axis=1), 3, axis=0)
        return {
            "positions": V[corners].astype(np.float32),
            "normals": normals.astype(np.float32),
            "centroids": centroids.astype(np.float32),
            "indices": None,
        }
    if mesh.normals is None:
        raise MeshlightError(
            f"{mesh.name}: {scene.render.shading} shading needs normals; compute them first "
            "(meshlight.compute_normals or meshlight.assembly.prepare_mesh)"
        )
    if mesh.normal_faces is None:  # shared vertices: draw with the faces as indices
        return {
            "positions": V.astype(np.float32),
            "normals": mesh.normals.astype(np.float32),
            "centroids": None,
            "indices": F.astype(np.uint32).reshape(-1),
        }
    return {  # per-corner normals: every corner its own vertex
        "positions": V[F.reshape(-1)].astype(np.float32),
        "normals": mesh.normals[mesh.normal_faces.reshape(-1)].astype(np.float32),
        "centroids": None,
        "indices": None,
    }


def _separate_specular(scene) -> bool:
    """Whether the scene asks for GL_SEPARATE_SPECULAR_COLOR."""
    return scene.light_model.color_control == "separate_specular_color"


_CM_MODES = {"ambient": 1, "diffuse": 2, "ambient_and_diffuse": 3, "specular": 4, "emission": 5}


def _color_material_defines(cm) -> dict[str, str]:
    """The shaders' GL_COLOR_MATERIAL switches: CM_MODE (0 off), CM_FRONT, CM_BACK."""
    face = "front_and_back" if cm is None else cm.face
    return {
        "CM_MODE": "0" if cm is None else str(_CM_MODES[cm.mode]),
        "CM_FRONT": "true" if face in ("front", "front_and_back") else "false",
        "CM_BACK": "true" if face in ("back", "front_and_back") else "false",
    }


def _area_lights_as_strata(scene):
    """The scene with each area light replaced by the lights the rasterizer expands it into
    (``lights.eye_space_lights``, each stratum at its centre): OpenGL has no area light, but
    a stratum is a spot light of exponent 1 and cutoff 90 degrees facing the area's normal
    (the spot factor max(-l . n_a, 0) is the emitter's cosine), set in eye space."""
    if not any(li.area is not None for li in scene.lights):
        return scene
    from ..camera import look_at
    from ..scene import Light
    from .lights import eye_space_lights

    cam = scene.camera
    eye = eye_space_lights(scene.lights, look_at(cam.eye, cam.target, cam.up))
    lights = []
    for row, source in enumerate(eye.source):  # a loop over lights, not pixels
        li = scene.lights[source]
        if li.area is None:
            lights.append(li)
            continue
        stratum = eye.area[row]
        lights.append(
            Light(
                space="eye",
                position=(*(float(x) for x in stratum.points()), 1.0),
                ambient=(*(float(x) for x in eye.ambient[row]), 1.0),
                diffuse=(*(float(x) for x in eye.diffuse[row]), 1.0),
                specular=(*(float(x) for x in eye.specular[row]), 1.0),
                spot_direction=tuple(float(x) for x in stratum.normal),
                spot_exponent=1.0,
                spot_cutoff=90.0,
                attenuation=tuple(float(x) for x in eye.attenuation[row]),
            )
        )
    return dataclasses.replace(scene, lights=tuple(lights))


def _rgba(color) -> list[float]:
    c = [float(x) for x in color]
    return c + [1.0] * (4 - len(c))


class OpenGLRenderer:
    """One scene set up in an OSMesa context: construct once, ``draw()`` per frame.

    ``mesh``: a prepared mesh (one object, placed as it is, in the scene's materials) or a
    ``World`` (its objects, each with its model matrix and materials). Setup (context,
    state, shaders, vertex buffers uploaded once as VBOs) happens in the constructor;
    ``draw()`` clears, draws, waits (glFinish) and reads the pixels back. Use as a context
    manager or call ``close()``.
    """

    def __init__(self, scene, mesh) -> None:
        world = mesh if isinstance(mesh, World) else World.of(as_mesh(mesh))
        scene = _area_lights_as_strata(scene)
        self._gl = _import_gl()
        GL = self._gl.GL
        s = int(scene.image.samples)
        self.scene = scene
        self.width, self.height = scene.image.width * s, scene.image.height * s
        self._buffer = (ctypes.c_ubyte * (self.width * self.height * 4))()  # OSMesa draws here
        self._pixels = np.empty((self.height, self.width, 4), dtype=np.uint8)
        self._ctx = self._gl.osmesa.OSMesaCreateContextExt(
            self._gl.osmesa.OSMESA_RGBA, 24, 0, 0, None
        )
        if not self._ctx:
            raise MeshlightError(f"could not create an OSMesa context; {INSTALL_HINT}")
        self._program = None
        self._centroid_location = None
        self._vbos: list[int] = []
        try:
            self._make_current()
            max_lights = int(GL.glGetIntegerv(GL.GL_MAX_LIGHTS))
            if len(scene.lights) > max_lights:
                raise MeshlightError(
                    f"lights: the scene has {len(scene.lights)} lights but this OpenGL "
                    f"supports at most GL_MAX_LIGHTS = {max_lights}; the OpenGL replay "
                    "cannot draw it (use fewer lights)"
                )
            self.path = self._choose_path(scene)
            self._set_state(scene, world)
            self._objects = [self._upload(_vertex_arrays(scene, o.mesh)) for o in world.objects]
            front, back = world.palettes(scene.material, scene.back_material)
            self._placements = [
                (o.model, o.is_identity, f, b)
                for o, f, b in zip(world.objects, front, back, strict=True)
            ]
            if self.path != "fixed-function":
                self._build_program(scene)
        except BaseException:
            self.close()
            raise

    # -- set-up -----------------------------------------------------------------------------

    def _make_current(self) -> None:
        ok = self._gl.osmesa.OSMesaMakeCurrent(
            self._ctx,
            self._buffer,
            self._gl.GL.GL_UNSIGNED_BYTE,
            self.width,
            self.height,
        )
        if not ok:
            raise MeshlightError(
                f"OSMesaMakeCurrent failed for a {self.width} x {self.height} buffer "
                "(image.width/height x image.samples too large?)"
            )

    @staticmethod
    def _choose_path(scene) -> str:
        """ "fixed-function", or which shader: see the module docstring."""
        shading = scene.render.shading
        mirror = scene.render.reflection == "phong"  # r . v is not in the fixed function
        if shading == "phong":
            return "phong-shader"
        if shading == "flat" and scene.render.flat_source == "provoking":  # GL_FLAT itself
            return "vertex-shader" if mirror else "fixed-function"
        if shading == "flat":
            positional = any(not light.is_directional for light in scene.lights)
            if positional or scene.light_model.local_viewer or mirror:
                return "centroid-shader"
            return "fixed-function"
        if scene.render.interpolation == "screen" or mirror:
            return "vertex-shader"
        return "fixed-function"

    def _set_state(self, scene, world: World) -> None:
        GL, GLU = self._gl.GL, self._gl.GLU
        cam, img = scene.camera, scene.image
        GL.glViewport(0, 0, self.width, self.height)
        bg = _rgba(img.background)
        GL.glClearColor(bg[0], bg[1], bg[2], 0.0)  # alpha 0 = not covered
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDisable(GL.GL_DITHER)
        if scene.culls_back_faces:
            GL.glEnable(GL.GL_CULL_FACE)
            GL.glCullFace(GL.GL_BACK)
        GL.glFrontFace(GL.GL_CCW)

        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadIdentity()
        GLU.gluPerspective(cam.fovy, img.width / img.height, cam.near, cam.far)
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadIdentity()
        for i, light in enumerate(scene.lights):  # eye-space lights: identity modelview
            if light.space == "eye":
                self._set_light(i, light)
        GLU.gluLookAt(*cam.eye, *cam.target, *cam.up)
        for i, light in enumerate(scene.lights):  # world lights: after gluLookAt
            if light.space != "eye":
                self._set_light(i, light)

        lm = scene.light_model
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, _rgba(lm.ambient))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(bool(lm.local_viewer)))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(bool(lm.two_side)))
        GL.glLightModeli(
            GL.GL_LIGHT_MODEL_COLOR_CONTROL,
            GL.GL_SEPARATE_SPECULAR_COLOR if _separate_specular(scene) else GL.GL_SINGLE_COLOR,
        )

        cm = scene.color_material
        if cm is None:
            GL.glDisable(GL.GL_COLOR_MATERIAL)
        else:
            face = {"front": GL.GL_FRONT, "back": GL.GL_BACK}.get(cm.face, GL.GL_FRONT_AND_BACK)
            mode = {
                "ambient": GL.GL_AMBIENT,
                "diffuse": GL.GL_DIFFUSE,
                "ambient_and_diffuse": GL.GL_AMBIENT_AND_DIFFUSE,
                "specular": GL.GL_SPECULAR,
                "emission": GL.GL_EMISSION,
            }[cm.mode]
            GL.glColorMaterial(face, mode)
            GL.glEnable(GL.GL_COLOR_MATERIAL)
        placed = any(not o.is_identity for o in world.objects)
        (GL.glEnable if placed else GL.glDisable)(GL.GL_NORMALIZE)
        GL.glEnable(GL.GL_LIGHTING)
        GL.glShadeModel(GL.GL_FLAT if scene.render.shading == "flat" else GL.GL_SMOOTH)

        fog = scene.fog
        if fog is not None:
            GL.glEnable(GL.GL_FOG)
            GL.glFogi(
                GL.GL_FOG_MODE,
                {"linear": GL.GL_LINEAR, "exp": GL.GL_EXP, "exp2": GL.GL_EXP2}[fog.mode],
            )
            GL.glFogfv(GL.GL_FOG_COLOR, _rgba(fog.color))
            GL.glFogf(GL.GL_FOG_START, float(fog.start))
            GL.glFogf(GL.GL_FOG_END, float(fog.end))
            GL.glFogf(GL.GL_FOG_DENSITY, float(fog.density))
            GL.glFogi(GL.GL_FOG_COORDINATE_SOURCE, GL.GL_FRAGMENT_DEPTH)
            GL.glHint(GL.GL_FOG_HINT, GL.GL_NICEST)

    def _set_material(self, side, m) -> None:
        GL = self._gl.GL
        GL.glMaterialfv(side, GL.GL_AMBIENT, _rgba(m.ambient))
        GL.glMaterialfv(side, GL.GL_DIFFUSE, _rgba(m.diffuse)[:3] + [1.0])  # alpha = coverage
        GL.glMaterialfv(side, GL.GL_SPECULAR, _rgba(m.specular))
        GL.glMaterialfv(side, GL.GL_EMISSION, _rgba(m.emission))
        GL.glMaterialf(side, GL.GL_SHININESS, float(m.shininess))

    def _set_light(self, i: int, light) -> None:
        GL = self._gl.GL
        li = GL.GL_LIGHT0 + i
        GL.glEnable(li)
        GL.glLightfv(li, GL.GL_AMBIENT, _rgba(light.ambient))
        GL.glLightfv(li, GL.GL_DIFFUSE, _rgba(light.diffuse))
        GL.glLightfv(li, GL.GL_SPECULAR, _rgba(light.specular))
        GL.glLightfv(li, GL.GL_POSITION, [float(x) for x in light.position])
        GL.glLightfv(li, GL.GL_SPOT_DIRECTION, [float(x) for x in light.spot_direction])
        GL.glLightf(li, GL.GL_SPOT_EXPONENT, float(light.spot_exponent))
        GL.glLightf(li, GL.GL_SPOT_CUTOFF, float(light.spot_cutoff))
        k0, k1, k2 = (float(x) for x in light.attenuation)
        GL.glLightf(li, GL.GL_CONSTANT_ATTENUATION, k0)
        GL.glLightf(li, GL.GL_LINEAR_ATTENUATION, k1)
        GL.glLightf(li, GL.GL_QUADRATIC_ATTENUATION, k2)

    def _upload(self, arrays: dict[str, np.ndarray | None]) -> SimpleNamespace:
        """One object's arrays as VBOs: their names and counts."""
        GL = self._gl.GL

        def vbo(target, data: np.ndarray | None) -> int | None:
            if data is None:
                return None
            name = int(GL.glGenBuffers(1))
            self._vbos.append(name)
            GL.glBindBuffer(target, name)
            GL.glBufferData(target, data.nbytes, np.ascontiguousarray(data), GL.GL_STATIC_DRAW)
            return name

        indices = arrays["indices"]
        return SimpleNamespace(
            positions=vbo(GL.GL_ARRAY_BUFFER, arrays["positions"]),
            normals=vbo(GL.GL_ARRAY_BUFFER, arrays["normals"]),
            centroids=vbo(GL.GL_ARRAY_BUFFER, arrays["centroids"]),
            colors=vbo(GL.GL_ARRAY_BUFFER, arrays["colors"]),
            indices=vbo(GL.GL_ELEMENT_ARRAY_BUFFER, indices),
            n_vertices=len(arrays["positions"]),
            n_indices=None if indices is None else len(indices),
        )

    def _draw_object(self, buffers: SimpleNamespace, model: np.ndarray, identity: bool) -> None:
        """One object's triangles from its buffers, placed by its model matrix (4, 4)."""
        GL = self._gl.GL
        self._bind(buffers)
        if not identity:
            GL.glPushMatrix()
            GL.glMultMatrixd(np.ascontiguousarray(model.T))  # column-major
        if buffers.n_indices is None:
            GL.glDrawArrays(GL.GL_TRIANGLES, 0, buffers.n_vertices)
        else:
            GL.glDrawElements(
                GL.GL_TRIANGLES, buffers.n_indices, GL.GL_UNSIGNED_INT, ctypes.c_void_p(0)
            )
        if not identity:
            GL.glPopMatrix()

    def _bind(self, buffers: SimpleNamespace) -> None:
        """Point the vertex arrays at one object's buffers."""
        GL = self._gl.GL
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers.positions)
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        GL.glVertexPointer(3, GL.GL_FLOAT, 0, ctypes.c_void_p(0))
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers.normals)
        GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
        GL.glNormalPointer(GL.GL_FLOAT, 0, ctypes.c_void_p(0))
        if self._centroid_location is not None:
            location = self._centroid_location
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers.centroids)
            GL.glEnableVertexAttribArray(location)
            GL.glVertexAttribPointer(location, 3, GL.GL_FLOAT, GL.GL_FALSE, 0, ctypes.c_void_p(0))
        if buffers.colors is not None:  # glColorPointer: RGB (alpha 1 = coverage)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers.colors)
            GL.glEnableClientState(GL.GL_COLOR_ARRAY)
            GL.glColorPointer(3, GL.GL_FLOAT, 0, ctypes.c_void_p(0))
        if buffers.indices is not None:
            GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, buffers.indices)

    def _build_program(self, scene) -> None:
        GL = self._gl.GL
        screen = scene.render.interpolation == "screen"
        fog_mode = 0 if scene.fog is None else _FOG_MODES[scene.fog.mode]
        defines = {
            "NUM_LIGHTS": str(len(scene.lights)),
            "LOCAL_VIEWER": "true" if scene.light_model.local_viewer else "false",
            "TWO_SIDE": "true" if scene.light_model.two_side else "false",
            "MIRROR": "true" if scene.render.reflection == "phong" else "false",
            "SEPARATE": "true" if _separate_specular(scene) else "false",
            **_color_material_defines(scene.color_material),
            "FOG_MODE": str(fog_mode),
            "AT_CENTROID": "true" if self.path == "centroid-shader" else "false",
        }
        if self.path == "phong-shader":
            vs_body, fs_body = _PHONG_VS, _PHONG_FS
        else:
            vs_body, fs_body = _VERTEX_LIT_VS, _VERTEX_LIT_FS
        flat = scene.render.shading == "flat" and self.path == "vertex-shader"
        vs = _glsl_header("vertex", screen, defines, flat) + _LIGHTING_GLSL + vs_body
        fs = _glsl_header("fragment", screen, defines, flat) + _LIGHTING_GLSL + fs_body
        program = self._program = link_program(GL, vs, fs)
        GL.glUseProgram(program)
        if self.path == "centroid-shader":
            self._centroid_location = GL.glGetAttribLocation(program, "face_centroid")

    # -- per frame --------------------------------------------------------------------------

    def draw(self) -> np.ndarray:
        """Clear, draw, glFinish and read back: (H*s, W*s, 4) uint8 RGBA, row 0 at the top.

        Alpha is 255 where a fragment was drawn and 0 elsewhere.
        """
        GL = self._gl.GL
        self._make_current()
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        for buffers, (model, identity, front, back) in zip(
            self._objects, self._placements, strict=True
        ):
            if front == back:
                self._set_material(GL.GL_FRONT_AND_BACK, front)
            else:
                self._set_material(GL.GL_FRONT, front)
                self._set_material(GL.GL_BACK, back)
            self._draw_object(buffers, model, identity)
        GL.glFinish()
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        GL.glReadPixels(
            0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, array=self._pixels
        )
        return self._pixels[::-1]  # GL's bottom row first -> image row 0 at the top

    def image(self):
        """Draw one frame as a meshlight ``Image`` (box-filtered down when supersampling)."""
        rgba = self.draw().astype(np.float64) / 255.0
        s = int(self.scene.image.samples)
        if s > 1:
            h, w = self.scene.image.height, self.scene.image.width
            rgba = rgba.reshape(h, s, w, s, 4).mean(axis=(1, 3))
        return Image(
            rgb=np.ascontiguousarray(rgba[..., :3]),
            mask=np.ascontiguousarray(rgba[..., 3]),
            background=tuple(self.scene.image.background[:3]),
        )

    def close(self) -> None:
        """Free the buffers, the program and the context (idempotent)."""
        if self._ctx is None:
            return
        GL = self._gl.GL
        try:
            self._make_current()
            if self._vbos:
                GL.glDeleteBuffers(len(self._vbos), self._vbos)
            if self._program is not None:
                GL.glUseProgram(0)
                GL.glDeleteProgram(self._program)
        finally:
            self._gl.osmesa.OSMesaDestroyContext(self._ctx)
            self._ctx = None

    def __enter__(self) -> OpenGLRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_opengl(scene, mesh):
    """Render ``scene`` with ``mesh`` (a Mesh or ``trimesh.Trimesh``; normals attached,
    except for flat), or a ``World`` of objects, through Mesa.

    Returns a meshlight ``Image``: rgb (H, W, 3) float64 = framebuffer / 255 (box-filtered
    over samples x samples when supersampling), mask (H, W) = coverage fraction.
    Raises MeshlightError if OSMesa is missing (with what to install) or the scene has more
    lights than GL_MAX_LIGHTS.
    """
    ok, why = opengl_available()
    if not ok:
        raise MeshlightError(why)
    with OpenGLRenderer(scene, mesh) as renderer:
        return renderer.image()
