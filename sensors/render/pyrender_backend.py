"""pyrender backends, through EGL (the default) or OSMesa, and the code all backends share.

Both draw the baked scene of `sensors.render.lighting` (one merged, pre-lit triangle soup) with
pyrender's unlit shader (`RenderFlags.FLAT`, which applies no sRGB or gamma transform to vertex
colours): one pass draws the lit colours and gives rgb and depth, a second pass draws the same
soup with each face's label group encoded in its colour and gives semantic and instance ids.

Textures (`sensors.render.textures`) are drawn by the first pass only: a textured face's colour
is its baked vertex colour times a texel of one atlas that holds every texture of the scene (the
relative albedo of each material), so all textured faces are one draw call whatever their
materials, and the label pass, which draws no texture, stays exact.

Two things make the ids exact:

- pyrender renders into a 4x multisampled framebuffer, whose resolve averages colours along
  edges (and reads depth at one sample, off the pixel centre). The backend makes pyrender
  allocate single-sampled renderbuffers instead, so every pixel is one fragment, sampled at
  the pixel centre, and the colour of that fragment is written unchanged.
- All corners of a face carry the same id colour, so interpolation returns it exactly
  (to far below 1/255).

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
from sensors.render.lighting import BakedScene, bake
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


def _code_colors(baked: BakedScene) -> np.ndarray:
    """(3 m, 4) uint8 corner colours carrying each face's label code (group + 1) in 24 bits."""
    if len(baked.groups) >= 1 << 24:
        raise SensorsError(f"{len(baked.groups)} distinct (semantic, instance) pairs: at most {(1 << 24) - 1} fit "
                           "in a colour-coded label pass")
    code = np.repeat(baked.face_group.astype(np.uint32) + 1, 3)
    return np.stack([code & 0xFF, (code >> 8) & 0xFF, (code >> 16) & 0xFF, np.full_like(code, 0xFF)],
                    axis=1).astype(np.uint8)


def _single_sample_framebuffers(renderer_module) -> None:
    """Make pyrender allocate its "multisampled" renderbuffers with 0 samples (plain ones).

    The resolve of a 4x multisampled colour buffer averages the colours of the samples along
    edges, which would invent label ids; without samples each pixel is one fragment at its centre.
    This affects every pyrender renderer created in the process afterwards.
    """
    original = renderer_module.glRenderbufferStorageMultisample
    if getattr(original, "_single_sample", False):
        return

    def storage(target, samples, internalformat, width, height):
        return original(target, 0, internalformat, width, height)

    storage._single_sample = True
    renderer_module.glRenderbufferStorageMultisample = storage


class PyrenderRenderer:
    """Shared implementation of the EGL and OSMesa backends (use `EGLRenderer` / `OSMesaRenderer`).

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
    """

    name = ""
    platform = ""

    def __init__(self, meshes: Sequence[RenderMesh], intrinsics: Intrinsics, lights: Sequence[Light] = (), *,
                 znear: float = 0.05, zfar: float = 30.0) -> None:
        check_setup(intrinsics, znear, zfar)
        claim_opengl_platform(self.platform)
        _check_library(self.platform)
        title = _PLATFORM_TITLE[self.platform]
        try:
            import pyrender
            import pyrender.renderer
        except Exception as exc:
            raise RendererUnavailable(f"{title} rendering is unavailable: importing pyrender with PYOPENGL_PLATFORM="
                                      f"{self.platform!r} failed ({type(exc).__name__}: {exc}); it needs pyrender, "
                                      f"PyOpenGL and {SYSTEM_PACKAGES[self.platform]}") from exc
        _single_sample_framebuffers(pyrender.renderer)
        self.intrinsics = intrinsics
        self.baked = bake(meshes, lights)
        self._semantic, self._instance = label_tables(self.baked.groups)
        self._flags = pyrender.RenderFlags.FLAT
        self._scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 1.0], ambient_light=[0.0, 0.0, 0.0])
        # pyrender's intrinsics camera puts pixel (u, v)'s centre at u + 0.5; ours is at u.
        camera = pyrender.IntrinsicsCamera(intrinsics.fx, intrinsics.fy, intrinsics.cx + 0.5, intrinsics.cy + 0.5,
                                           znear=znear, zfar=zfar)
        self._camera = self._scene.add(camera, pose=np.eye(4))
        self._lit = self._codes = None
        if self.baked.n_faces:
            # Back faces are culled, as TinyRenderer does, so all backends draw the same fragments.
            material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0], doubleSided=False)
            positions = self.baked.positions
            self._lit = self._scene.add(pyrender.Mesh(self._lit_primitives(pyrender, material)))
            self._codes = self._scene.add(pyrender.Mesh([pyrender.Primitive(
                positions=positions, color_0=_code_colors(self.baked), material=material)]))
        try:
            self._renderer = pyrender.OffscreenRenderer(intrinsics.width, intrinsics.height)
        except Exception as exc:
            raise RendererUnavailable(f"{title} rendering is unavailable: creating an off-screen context failed "
                                      f"({type(exc).__name__}: {exc}); it needs {SYSTEM_PACKAGES[self.platform]}"
                                      ) from exc

    def _lit_primitives(self, pyrender, plain) -> list:
        """The lit soup: faces without a texture in their baked colours, textured faces times the atlas.

        Two draw calls rather than one atlas over every face: on llvmpipe a texture sample for each
        fragment of the (mostly painted) walls and ceilings costs more than a second draw call.
        """
        baked = self.baked
        textured = np.repeat(baked.face_texture >= 0, 3)
        out = []
        if not textured.all():
            out.append(pyrender.Primitive(positions=baked.positions[~textured], color_0=baked.colors[~textured],
                                          material=plain))
        if textured.any():
            atlas = build_atlas(baked.textures)
            corners = baked.positions[textured].reshape(-1, 3, 3)
            uv = atlas_uv(corners, baked.face_texture[baked.face_texture >= 0], atlas).reshape(-1, 2)
            texture = pyrender.Texture(source=atlas.image, source_channels="RGB", sampler=pyrender.Sampler(
                magFilter=pyrender.GLTF.LINEAR, minFilter=pyrender.GLTF.LINEAR_MIPMAP_LINEAR))
            material = pyrender.MetallicRoughnessMaterial(
                baseColorFactor=[COLOR_FACTOR, COLOR_FACTOR, COLOR_FACTOR, 1.0], baseColorTexture=texture,
                doubleSided=False)
            out.append(pyrender.Primitive(positions=baked.positions[textured], color_0=baked.colors[textured],
                                          texcoord_0=uv, material=material))
        return out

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
        if self._lit is None:
            return RenderOutput(np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.float32),
                                np.zeros((h, w), np.uint16), np.zeros((h, w), np.uint16))
        self._scene.set_pose(self._camera, T @ CV_TO_GL)
        self._lit.mesh.is_visible, self._codes.mesh.is_visible = True, False
        rgb, depth = self._renderer.render(self._scene, self._flags)
        self._lit.mesh.is_visible, self._codes.mesh.is_visible = False, True
        coded, _ = self._renderer.render(self._scene, self._flags)
        c = coded.astype(np.uint32)
        code = c[..., 0] | (c[..., 1] << 8) | (c[..., 2] << 16)
        return RenderOutput(np.ascontiguousarray(rgb), np.ascontiguousarray(depth, dtype=np.float32),
                            self._semantic[code], self._instance[code])

    def close(self) -> None:
        """Release the GL context; idempotent."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.delete()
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
