"""pyrender backends, through EGL (the default) or OSMesa, and the code all backends share.

Both draw the baked scene of `sensors.render.lighting` (one merged, pre-lit triangle soup)
straight through OpenGL, in a context pyrender makes, and give what pyrender's unlit pass
(`RenderFlags.FLAT`, no sRGB or gamma transform of vertex colours) over the lit soup and a second
pass over the soup in label colours gave, bit for bit, for less than half the work:

- One pass draws the lit colours into one colour target and each face's index into a second,
  float32 target (exact below 2**24), with the depth of the same fragments: the shaders compute
  the colour and position with pyrender's expressions, so the same bits. The pass draws the faces
  without a texture, then the textured ones (`_make_draws`).
- Labels are those of the first face in face order among the faces at a pixel's depth, as a pass
  over all faces in their order gives. Only where a textured face meets an untextured one at
  exactly the same depth can the first pass have kept another; the textured faces are drawn once
  more, at equal depth only, into the face target blended by minimum (`_settle_ties`).

Textures (`sensors.render.textures`) are drawn by the textured faces' draw call only: a textured
face's colour is its baked vertex colour times a texel of one atlas that holds every texture of
the scene (the relative albedo of each material), so all textured faces are one draw call
whatever their materials. Each draw call draws only the faces of the cells (`CULL_CELL` cubes)
whose bounding boxes meet the view, in their order: a face outside the view gives no fragment, so
the images are those of drawing all faces, for the vertex work of a fifth of them.

Two things make the ids exact:

- The framebuffer is single-sampled (pyrender's own is 4x multisampled, whose resolve averages
  colours along edges), so every pixel is one fragment, sampled at the pixel centre, and the
  face index of that fragment is written unchanged.
- The face index is passed from the vertices unchanged (``flat``), an integer that float32
  holds exactly.

PyOpenGL binds its platform (EGL, OSMesa, GLX) when `OpenGL.platform` is first imported, from
the ``PYOPENGL_PLATFORM`` environment variable, and never again: one process can use either the
EGL or the OSMesa backend, not both. The backend sets the variable when OpenGL is not yet
imported, and raises `RendererUnavailable` if OpenGL is already bound to another platform.

Camera poses arrive with OpenCV axes (x right, y down, z forward) and are converted to OpenGL's
(x right, y up, z backward) here and in the TinyRenderer backend only.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Sequence

import numpy as np

from sensors.camera import Intrinsics
from sensors.errors import RendererUnavailable, SensorsError
from sensors.render.base import Light, RenderMesh, RenderOutput
from sensors.render.lighting import BAKE_THREADS, BakedScene, bake
from sensors.render.textures import COLOR_FACTOR, atlas_uv, build_atlas

#: Maps OpenCV camera axes to OpenGL camera axes (right-multiply a camera-to-world pose).
CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])

#: What each OpenGL platform needs from the system, as Debian packages.
SYSTEM_PACKAGES = {
    "egl": "libEGL with Mesa's drivers (Debian: apt-get install libegl1 libgl1-mesa-dri)",
    "osmesa": "libOSMesa (Debian: apt-get install libosmesa6)",
}

_PLATFORM_TITLE = {"egl": "EGL", "osmesa": "OSMesa"}
#: The shared libraries PyOpenGL loads for each platform on Linux, by soname.
_LIBRARIES = {"egl": ("libEGL.so.1", "libEGL.so"), "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")}


def _check_library(platform: str) -> None:
    """Raise `RendererUnavailable` naming the library and package if `platform`'s library cannot load.

    Checked before PyOpenGL is imported: its own failure surfaces later as an obscure
    AttributeError on a missing function table, after the platform is already bound.
    """
    if not sys.platform.startswith("linux"):
        return
    errors = []
    for soname in _LIBRARIES[platform]:
        try:
            ctypes.CDLL(soname)
            return
        except OSError as exc:
            errors.append(str(exc))
    raise RendererUnavailable(f"{_PLATFORM_TITLE[platform]} rendering is unavailable: {_LIBRARIES[platform][0]} "
                              f"cannot be loaded ({errors[0]}); install {SYSTEM_PACKAGES[platform]}")


def opengl_platform_in_use() -> str | None:
    """The platform PyOpenGL is bound to in this process ("egl", "osmesa", "glx", ...), or None.

    None means `OpenGL.platform` is not imported yet, so a backend may still choose.
    """
    module = sys.modules.get("OpenGL.platform")
    if module is None:
        return None
    platform = getattr(module, "PLATFORM", None)
    if platform is None:
        return None
    return type(platform).__name__.lower().removesuffix("platform")


def claim_opengl_platform(platform: str) -> None:
    """Bind this process's PyOpenGL to `platform` ("egl" or "osmesa"), or say why it cannot be.

    Raises
    ------
    RendererUnavailable
        If OpenGL is already initialised in this process for another platform.
    """
    in_use = opengl_platform_in_use()
    if in_use is None:
        os.environ["PYOPENGL_PLATFORM"] = platform
    elif in_use != platform:
        raise RendererUnavailable(
            f"OpenGL is already initialised for {in_use!r} in this process; {_PLATFORM_TITLE[platform]} needs "
            "a process of its own (PYOPENGL_PLATFORM is read once, when OpenGL is first imported)")


def check_pose(T_world_camera: np.ndarray) -> np.ndarray:
    """`T_world_camera` as a (4, 4) float64 rigid transform, or `SensorsError` saying what is wrong."""
    T = np.asarray(T_world_camera, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise SensorsError(f"T_world_camera: shape {T.shape}, expected a finite (4, 4) pose")
    R = T[:3, :3]
    if (not np.allclose(R @ R.T, np.eye(3), atol=1e-5) or abs(np.linalg.det(R) - 1.0) > 1e-5
            or not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0])):
        raise SensorsError(f"T_world_camera is not a rigid transform (rotation block {R.round(4).tolist()}, "
                           f"last row {T[3].tolist()}); expected [[R, t], [0, 0, 0, 1]] with R orthonormal, det 1")
    return T


def check_setup(intrinsics: Intrinsics, znear: float, zfar: float) -> None:
    """Validate the arguments every backend constructor takes."""
    if not isinstance(intrinsics, Intrinsics):
        raise SensorsError(f"intrinsics: got {type(intrinsics).__name__}, expected sensors.camera.Intrinsics")
    if not (np.isfinite(znear) and np.isfinite(zfar) and 0 < znear < zfar):
        raise SensorsError(f"clip range znear={znear!r}, zfar={zfar!r}: need 0 < znear < zfar (metres)")


def label_tables(groups: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(g + 1,) uint16 semantic and instance ids per label code; code 0 (nothing drawn) maps to 0.

    Code c >= 1 stands for ``groups[c - 1]`` (see `BakedScene.groups`).
    """
    semantic = np.concatenate([[0], groups[:, 0]]).astype(np.uint16)
    instance = np.concatenate([[0], groups[:, 1]]).astype(np.uint16)
    return semantic, instance


#: The shaders: the lit colour as pyrender's unlit (`RenderFlags.FLAT`) shader computes it (the same
#: expressions, so the same bits: even its identity model and instance matrices M and inst_m stay,
#: since the product's rounding follows its order), and each face's index into a second target.
_VERTEX_SHADER = """
layout(location = 0) in vec3 position;
layout(location = 1) in vec4 color_0;
layout(location = 2) in uint face;
layout(location = 3) in mat4 inst_m;
#ifdef TEXTURED
layout(location = 7) in vec2 texcoord_0;
out vec2 uv_0;
#endif
uniform mat4 M;
uniform mat4 V;
uniform mat4 P;
out vec4 color_multiplier;
flat out uint face_index;

void main()
{
    gl_Position = P * V * M * inst_m * vec4(position, 1);
    color_multiplier = color_0;
    face_index = face;
#ifdef TEXTURED
    uv_0 = texcoord_0;
#endif
}
"""
_FRAGMENT_SHADER = """
uniform vec4 base_color_factor;
#ifdef TEXTURED
uniform sampler2D base_color_texture;
in vec2 uv_0;
#endif
in vec4 color_multiplier;
flat in uint face_index;
layout(location = 0) out vec4 frag_color;
layout(location = 1) out float frag_face;

void main()
{
    vec4 base_color = base_color_factor;
#ifdef TEXTURED
    base_color = base_color * texture(base_color_texture, uv_0);
#endif
    base_color *= color_multiplier;
    frag_color = clamp(base_color, 0.0, 1.0);
    frag_face = float(face_index);
}
"""


def _program(gl, textured: bool) -> int:
    """The linked program of `_VERTEX_SHADER` and `_FRAGMENT_SHADER`, with or without the texture."""
    from OpenGL.GL import shaders

    header = "#version 330 core\n" + ("#define TEXTURED\n" if textured else "")
    return shaders.compileProgram(shaders.compileShader(header + _VERTEX_SHADER, gl.GL_VERTEX_SHADER),
                                  shaders.compileShader(header + _FRAGMENT_SHADER, gl.GL_FRAGMENT_SHADER))


#: Edge of the cubes (metres) the faces of a draw call are grouped in to be culled against the view.
CULL_CELL = 1.0
#: How far (pixels) beyond the image edges a cell must lie to be culled: the test only needs to be
#: conservative, since a face outside the view gives no fragment.
CULL_MARGIN_PX = 4.0


class _Cells:
    """The faces of a draw call grouped by the `CULL_CELL` cube their centroid lies in, with each
    group's bounding box (of its faces' corners, however far they reach out of the cube)."""

    def __init__(self, corners: np.ndarray) -> None:
        cube = np.floor(corners.mean(axis=1) / CULL_CELL).astype(np.int64)
        cube -= cube.min(axis=0, initial=0)
        span = cube.max(axis=0, initial=0) + 1
        # One scalar key per cube: a 1-D unique is several times faster than one of rows.
        _, face_cell = np.unique((cube[:, 0] * span[1] + cube[:, 1]) * span[2] + cube[:, 2], return_inverse=True)
        self.face_cell = face_cell.ravel()
        n = int(self.face_cell.max()) + 1 if len(self.face_cell) else 0
        self.lo, self.hi = np.full((n, 3), np.inf), np.full((n, 3), -np.inf)
        np.minimum.at(self.lo, self.face_cell, corners.min(axis=1))
        np.maximum.at(self.hi, self.face_cell, corners.max(axis=1))

    def visible(self, normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        """(cells,) bool: False where a box lies wholly outside one of the planes ``n . x + d >= 0``."""
        reach = self.hi @ np.maximum(normals, 0.0).T + self.lo @ np.minimum(normals, 0.0).T + offsets
        return (reach >= 0.0).all(axis=1)


def _view_planes(intrinsics: Intrinsics, zfar: float, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(6, 3) normals and (6,) offsets, world frame, of the planes bounding the view of camera pose `T`
    (OpenCV axes) with `CULL_MARGIN_PX` to spare: in front of the camera, within `zfar` (plus a metre),
    and inside the four image edges (pixel centres at integer u, v; the image spans -0.5 to w - 0.5)."""
    k = intrinsics
    m = 0.5 + CULL_MARGIN_PX
    camera = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [k.fx, 0.0, k.cx + m], [-k.fx, 0.0, k.width - 1 + m - k.cx],
                       [0.0, k.fy, k.cy + m], [0.0, -k.fy, k.height - 1 + m - k.cy]])
    normals = camera @ T[:3, :3].T
    offsets = -normals @ T[:3, 3] + np.array([0.0, zfar + 1.0, 0.0, 0.0, 0.0, 0.0])
    return normals, offsets


class _Draw:
    """One draw call of the pass: a subset of the baked faces (in their order), its program and buffers.

    Colours are uploaded as pyrender uploads them (float32 of c / 255), so that they interpolate to
    the same values; each corner carries its face's index in the baked soup, passed flat.
    """

    def __init__(self, gl, baked: BakedScene, faces: np.ndarray, uv: np.ndarray | None, texture,
                 color_factor: float) -> None:
        corners = (faces[:, None] * 3 + np.arange(3)).ravel()
        self.count = len(corners)
        self.cells = _Cells(baked.positions[corners].reshape(-1, 3, 3))
        self._corner_ids = np.arange(self.count, dtype=np.uint32).reshape(-1, 3)
        self.program = _program(gl, texture is not None)
        self.texture = texture
        self._gl = gl
        self._factor = np.array([color_factor, color_factor, color_factor, 1.0], np.float32)
        self.vao = gl.glGenVertexArrays(1)
        gl.glBindVertexArray(self.vao)
        face = np.repeat(faces.astype(np.uint32), 3)
        attributes = [(0, baked.positions[corners], 3), (1, (baked.colors[corners] / 255.0).astype(np.float32), 4),
                      (2, face, 1)] + ([(7, uv.astype(np.float32), 2)] if uv is not None else [])
        self.buffers = list(gl.glGenBuffers(len(attributes) + 2))
        for (location, data, size), buffer in zip(attributes, self.buffers):
            self._upload(buffer, data)
            if data.dtype == np.uint32:
                gl.glVertexAttribIPointer(location, size, gl.GL_UNSIGNED_INT, 0, None)
            else:
                gl.glVertexAttribPointer(location, size, gl.GL_FLOAT, gl.GL_FALSE, 0, None)
            gl.glEnableVertexAttribArray(location)
        # pyrender's one instance pose (identity), in locations 3-6, one column each.
        self._upload(self.buffers[-2], np.eye(4, dtype=np.float32))
        for column in range(4):
            gl.glVertexAttribPointer(3 + column, 4, gl.GL_FLOAT, gl.GL_FALSE, 64, ctypes.c_void_p(16 * column))
            gl.glVertexAttribDivisor(3 + column, 1)
            gl.glEnableVertexAttribArray(3 + column)
        gl.glBindVertexArray(0)

    def _upload(self, buffer: int, data: np.ndarray) -> None:
        data = np.ascontiguousarray(data)
        self._gl.glBindBuffer(self._gl.GL_ARRAY_BUFFER, buffer)
        self._gl.glBufferData(self._gl.GL_ARRAY_BUFFER, data.nbytes, data, self._gl.GL_STATIC_DRAW)

    def draw(self, V: np.ndarray, P: np.ndarray, planes: tuple[np.ndarray, np.ndarray], program: int | None = None
             ) -> None:
        """Draw the faces of the cells that may lie in view (`_Cells.visible`), in their order, with
        this draw's program or, for face indices only, another (`program`, which samples no texture)."""
        faces = np.flatnonzero(self.cells.visible(*planes)[self.cells.face_cell])
        if not len(faces):
            return
        gl = self._gl
        program = program or self.program
        gl.glUseProgram(program)
        gl.glUniformMatrix4fv(gl.glGetUniformLocation(program, "M"), 1, gl.GL_TRUE, np.eye(4, dtype=np.float32))
        gl.glUniformMatrix4fv(gl.glGetUniformLocation(program, "V"), 1, gl.GL_TRUE, V.astype(np.float32))
        gl.glUniformMatrix4fv(gl.glGetUniformLocation(program, "P"), 1, gl.GL_TRUE, P.astype(np.float32))
        gl.glUniform4fv(gl.glGetUniformLocation(program, "base_color_factor"), 1, self._factor)
        if self.texture is not None and program == self.program:
            gl.glActiveTexture(gl.GL_TEXTURE0)
            self.texture._bind()
            gl.glUniform1i(gl.glGetUniformLocation(program, "base_color_texture"), 0)
        gl.glBindVertexArray(self.vao)
        # Culled faces would give no fragment; the others are drawn in the same order, so the images
        # are those of drawing every face (only the vertex work of the culled ones is saved).
        indices = self._corner_ids[faces]
        gl.glBindBuffer(gl.GL_ELEMENT_ARRAY_BUFFER, self.buffers[-1])
        gl.glBufferData(gl.GL_ELEMENT_ARRAY_BUFFER, indices.nbytes, indices, gl.GL_STREAM_DRAW)
        gl.glDrawElementsInstanced(gl.GL_TRIANGLES, indices.size, gl.GL_UNSIGNED_INT, None, 1)
        gl.glBindVertexArray(0)

    def delete(self) -> None:
        gl = self._gl
        gl.glDeleteVertexArrays(1, [self.vao])
        gl.glDeleteBuffers(len(self.buffers), self.buffers)
        gl.glDeleteProgram(self.program)
        if self.texture is not None:
            self.texture.delete()


def _framebuffer(gl, width: int, height: int) -> tuple[int, list]:
    """A single-sampled framebuffer: RGBA8 colours, R32F face indices, 24-bit depth.

    Single samples make every pixel one fragment at its centre, written unchanged: a multisample
    resolve would average colours along edges and invent label ids.
    """
    renderbuffers = list(gl.glGenRenderbuffers(3))
    fbo = gl.glGenFramebuffers(1)
    gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
    for rb, fmt, attachment in zip(renderbuffers, (gl.GL_RGBA8, gl.GL_R32F, gl.GL_DEPTH_COMPONENT24),
                                   (gl.GL_COLOR_ATTACHMENT0, gl.GL_COLOR_ATTACHMENT1, gl.GL_DEPTH_ATTACHMENT)):
        gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, rb)
        gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, fmt, width, height)
        gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, attachment, gl.GL_RENDERBUFFER, rb)
    gl.glDrawBuffers(2, [gl.GL_COLOR_ATTACHMENT0, gl.GL_COLOR_ATTACHMENT1])
    status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
    if status != gl.GL_FRAMEBUFFER_COMPLETE:
        raise RendererUnavailable(f"the off-screen framebuffer is incomplete (status {status:#x})")
    return fbo, renderbuffers


def _linear_depth(buffer: bytes, height: int, width: int, znear: float, zfar: float) -> np.ndarray:
    """(H, W) float32 metres along camera z of a depth buffer read bottom row first (0: nothing drawn).

    The float32 expressions of pyrender's `Renderer._read_main_framebuffer`, so the same bits.
    """
    d = np.flip(np.frombuffer(buffer, np.float32).reshape(height, width), axis=0)
    empty = d == 1.0
    d = 2.0 * d - 1.0
    depth = (2.0 * znear * zfar) / (zfar + znear - d * (zfar - znear))
    depth[empty] = 0.0
    return depth


class PyrenderRenderer:
    """Shared implementation of the EGL and OSMesa backends (use `EGLRenderer` / `OSMesaRenderer`).

    pyrender makes the GL context (`OffscreenRenderer`) and uploads the atlas (`Texture`); the pass
    itself is drawn here, straight through OpenGL, into one framebuffer with two colour targets:
    the lit colours and each face's index come from the same fragments, and depth from the same
    depth buffer (see the module docstring).

    Parameters
    ----------
    meshes : sequence of RenderMesh
        World-frame meshes.
    intrinsics : Intrinsics
        The camera; images are (intrinsics.height, intrinsics.width).
    lights : sequence of Light
        Lamps baked into the colours.
    znear, zfar : float
        Clip range along the camera z axis, metres; depth is 0 where nothing lies within it.
    threads : int
        Threads of the lighting bake (`sensors.render.lighting.bake`); the images do not depend on it.
    """

    name = ""
    platform = ""

    def __init__(self, meshes: Sequence[RenderMesh], intrinsics: Intrinsics, lights: Sequence[Light] = (), *,
                 znear: float = 0.05, zfar: float = 30.0, threads: int = BAKE_THREADS) -> None:
        check_setup(intrinsics, znear, zfar)
        claim_opengl_platform(self.platform)
        _check_library(self.platform)
        title = _PLATFORM_TITLE[self.platform]
        try:
            import pyrender
            from OpenGL import GL
        except Exception as exc:
            raise RendererUnavailable(f"{title} rendering is unavailable: importing pyrender with PYOPENGL_PLATFORM="
                                      f"{self.platform!r} failed ({type(exc).__name__}: {exc}); it needs pyrender, "
                                      f"PyOpenGL and {SYSTEM_PACKAGES[self.platform]}") from exc
        self.intrinsics = intrinsics
        self.baked = bake(meshes, lights, threads=threads)
        if self.baked.n_faces >= 1 << 24:
            raise SensorsError(f"{self.baked.n_faces} faces: at most {(1 << 24) - 1} have exact float32 indices "
                               "(the face index target)")
        # Per face index, then the background (index n_faces, what the face target is cleared to).
        semantic, instance = label_tables(self.baked.groups)
        code = np.append(self.baked.face_group + 1, 0)
        self._semantic, self._instance = semantic[code], instance[code]
        self._znear, self._zfar = znear, zfar
        # pyrender's intrinsics camera puts pixel (u, v)'s centre at u + 0.5; ours is at u.
        camera = pyrender.IntrinsicsCamera(intrinsics.fx, intrinsics.fy, intrinsics.cx + 0.5, intrinsics.cy + 0.5,
                                           znear=znear, zfar=zfar)
        self._P = camera.get_projection_matrix(width=intrinsics.width, height=intrinsics.height)
        self._gl, self._draws, self._fbo = GL, [], None
        try:
            self._renderer = pyrender.OffscreenRenderer(intrinsics.width, intrinsics.height)
        except Exception as exc:
            raise RendererUnavailable(f"{title} rendering is unavailable: creating an off-screen context failed "
                                      f"({type(exc).__name__}: {exc}); it needs {SYSTEM_PACKAGES[self.platform]}"
                                      ) from exc
        if self.baked.n_faces:
            self._fbo, self._renderbuffers = _framebuffer(GL, intrinsics.width, intrinsics.height)
            self._draws = self._make_draws(pyrender)

    def _make_draws(self, pyrender) -> list[_Draw]:
        """The draw calls: faces without a texture in their baked colours, textured faces times the atlas.

        Two draw calls rather than one atlas over every face: on llvmpipe a texture sample for each
        fragment of the (mostly painted) walls and ceilings costs more than a second draw call.
        """
        baked, gl = self.baked, self._gl
        textured = baked.face_texture >= 0
        draws = []
        if not textured.all():
            draws.append(_Draw(gl, baked, np.flatnonzero(~textured), None, None, 1.0))
        if textured.any():
            faces = np.flatnonzero(textured)
            atlas = build_atlas(baked.textures)
            corners = baked.positions[np.repeat(textured, 3)].reshape(-1, 3, 3)
            uv = atlas_uv(corners, baked.face_texture[faces], atlas).reshape(-1, 2)
            texture = pyrender.Texture(source=atlas.image, source_channels="RGB", sampler=pyrender.Sampler(
                magFilter=pyrender.GLTF.LINEAR, minFilter=pyrender.GLTF.LINEAR_MIPMAP_LINEAR))
            texture._add_to_context()
            draws.append(_Draw(gl, baked, faces, uv, texture, COLOR_FACTOR))
        return draws

    def render(self, T_world_camera: np.ndarray) -> RenderOutput:
        """Render one frame.

        Parameters
        ----------
        T_world_camera : (4, 4) float64
            Camera-to-world pose, OpenCV camera axes, metres.

        Returns
        -------
        RenderOutput
            rgb (H, W, 3) uint8, depth (H, W) float32 metres along camera z (0: no hit),
            semantic and instance (H, W) uint16.
        """
        if self._renderer is None:
            raise SensorsError(f"{self.name} renderer: render() after close()")
        T = check_pose(T_world_camera)
        h, w = self.intrinsics.height, self.intrinsics.width
        if not self._draws:
            return RenderOutput(np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32),
                                np.zeros((h, w), np.uint16), np.zeros((h, w), np.uint16))
        self._renderer._platform.make_current()
        self._draw_pass(T)
        rgb, depth, face = self._read_pass(h, w)
        # A fragment exactly at the far plane's depth may pass the second pass's test on the cleared
        # depth; pyrender's test (less) would have dropped it, so such pixels show nothing.
        face[depth == 0] = self.baked.n_faces
        return RenderOutput(rgb, depth, self._semantic[face], self._instance[face])

    def _draw_pass(self, T: np.ndarray) -> None:
        """Draw the scene seen from pose `T` into the framebuffer, as pyrender's unlit pass (its view
        matrix, the inverse of the OpenGL camera pose), with back faces culled."""
        gl = self._gl
        V = np.linalg.inv(T @ CV_TO_GL)
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._fbo)
        gl.glViewport(0, 0, self.intrinsics.width, self.intrinsics.height)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glDepthMask(gl.GL_TRUE)
        gl.glDepthFunc(gl.GL_LESS)
        gl.glDepthRange(0.0, 1.0)
        # Back faces are culled, as TinyRenderer does, so all backends draw the same fragments.
        gl.glEnable(gl.GL_CULL_FACE)
        gl.glCullFace(gl.GL_BACK)
        gl.glBlendEquation(gl.GL_FUNC_ADD)
        gl.glDisable(gl.GL_BLEND)
        gl.glDrawBuffers(2, [gl.GL_COLOR_ATTACHMENT0, gl.GL_COLOR_ATTACHMENT1])
        gl.glClearBufferfv(gl.GL_COLOR, 0, np.array([0.0, 0.0, 0.0, 1.0], np.float32))
        gl.glClearBufferfv(gl.GL_COLOR, 1, np.array([self.baked.n_faces, 0.0, 0.0, 0.0], np.float32))
        gl.glClearBufferfv(gl.GL_DEPTH, 0, np.ones(1, np.float32))
        planes = _view_planes(self.intrinsics, self._zfar, T)
        for draw in self._draws:
            draw.draw(V, self._P, planes)
        self._settle_ties(V, planes)
        gl.glUseProgram(0)

    def _settle_ties(self, V: np.ndarray, planes: tuple[np.ndarray, np.ndarray]) -> None:
        """Give each pixel the lowest face index among the faces at its depth, as one pass over all
        faces in their order would (the first of them wins a "less" depth test).

        The pass draws the untextured faces, then the textured ones, so where faces of both kinds
        meet at exactly the same depth it keeps the first untextured one, which is also the first
        of its kind in face order: only a textured face can beat it. The textured faces are drawn
        again, at equal depth only, into the face index target alone, blended by minimum.
        """
        if len(self._draws) < 2:
            return
        gl = self._gl
        gl.glDepthFunc(gl.GL_EQUAL)
        gl.glDepthMask(gl.GL_FALSE)
        gl.glDrawBuffers(2, [gl.GL_NONE, gl.GL_COLOR_ATTACHMENT1])
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendEquation(gl.GL_MIN)
        self._draws[1].draw(V, self._P, planes, program=self._draws[0].program)
        gl.glBlendEquation(gl.GL_FUNC_ADD)
        gl.glDisable(gl.GL_BLEND)
        gl.glDrawBuffers(2, [gl.GL_COLOR_ATTACHMENT0, gl.GL_COLOR_ATTACHMENT1])

    def _read_pass(self, h: int, w: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb, depth, face index) of the framebuffer, top row first."""
        gl = self._gl
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT0)
        rgb = np.frombuffer(gl.glReadPixels(0, 0, w, h, gl.GL_RGB, gl.GL_UNSIGNED_BYTE), np.uint8)
        gl.glReadBuffer(gl.GL_COLOR_ATTACHMENT1)
        face = np.frombuffer(gl.glReadPixels(0, 0, w, h, gl.GL_RED, gl.GL_FLOAT), np.float32)
        depth = _linear_depth(gl.glReadPixels(0, 0, w, h, gl.GL_DEPTH_COMPONENT, gl.GL_FLOAT), h, w,
                              self._znear, self._zfar)
        return (np.ascontiguousarray(np.flip(rgb.reshape(h, w, 3), axis=0)), depth,
                np.flip(face.reshape(h, w), axis=0).astype(np.int64))

    def close(self) -> None:
        """Release the GL objects and the context; idempotent."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer._platform.make_current()
            for draw in self._draws:
                draw.delete()
            if self._fbo is not None:
                self._gl.glDeleteFramebuffers(1, [self._fbo])
                self._gl.glDeleteRenderbuffers(len(self._renderbuffers), self._renderbuffers)
            self._draws, self._fbo = [], None
            # pyrender's own `delete` ends with a full gc.collect, which costs a tenth of a second in a
            # bare process and more the more objects a process holds: the same release without it.
            offscreen = self._renderer
            offscreen._renderer.delete()
            offscreen._platform.delete_context()
            offscreen._renderer = offscreen._platform = None
            self._renderer = None

    def __enter__(self) -> PyrenderRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class EGLRenderer(PyrenderRenderer):
    """pyrender through EGL (Mesa's llvmpipe on CPUs, or a GPU's driver). See `PyrenderRenderer`."""

    name = "egl"
    platform = "egl"


class OSMesaRenderer(PyrenderRenderer):
    """pyrender through OSMesa (software only); needs a process where EGL was not initialised."""

    name = "osmesa"
    platform = "osmesa"
