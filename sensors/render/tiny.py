"""pybullet's TinyRenderer backend: a CPU rasteriser that needs no OpenGL at all.

The baked scene of `sensors.render.lighting` is loaded into a private DIRECT pybullet client as
one static body per label group (so the segmentation mask, which holds body ids, maps back to
semantic and instance ids exactly). TinyRenderer has no per-vertex colours, so the baked colours
are carried by a texture atlas: each face maps onto its own 8 x 8 block of texels holding its
corner colours interpolated, which under TinyRenderer's nearest-texel sampling approximates the
colour interpolation of the OpenGL backends in eight steps per face. TinyRenderer's own lighting
is switched off (ambient coefficient 1, diffuse and specular 0).

Material textures (`RenderMesh.texture`) are not drawn here, by choice: every face shows its
baked colour, which for a textured mesh is the texture's mean colour. The colour atlas already
spends TinyRenderer's one texture per body on lighting, and multiplying a pattern in would mean
baking it per face into that atlas at far more than 8 x 8 texels. Depth and labels do not depend
on textures, so they agree with the OpenGL backends all the same.

TinyRenderer samples pixel column u at window x = u and row v at window y = H - 1 - v (where
OpenGL samples at half-integers), so its projection matrix is OpenGL's for the intrinsics with
the principal point moved by (0, +1) pixel; depth is read back from its OpenGL-style z-buffer.
"""

from __future__ import annotations

import struct
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sensors.camera import Intrinsics
from sensors.errors import RendererUnavailable, SensorsError
from sensors.quiet import import_pybullet
from sensors.render.base import Light, RenderMesh, RenderOutput
from sensors.render.lighting import BAKE_THREADS, bake
from sensors.render.pyrender_backend import CV_TO_GL, check_pose, check_setup, label_tables

#: pybullet rejects visual meshes of more than 131072 vertices; bodies are cut well below that.
_FACES_PER_BODY = 40000
#: Texels per face side in the colour atlas, and the atlas width in texels.
_BLOCK = 8
_ATLAS_WIDTH = 2048


def opengl_projection(intrinsics: Intrinsics, znear: float, zfar: float, cx: float, cy: float) -> np.ndarray:
    """(4, 4) float64 OpenGL projection matrix of a pinhole camera with principal point (`cx`, `cy`).

    A point at (x, y, z) in OpenCV camera axes (z > 0 in front; OpenGL's are (x, -y, -z)) lands
    at window x = fx x / z + cx and window y = height - (fy y / z + cy), window y counting up
    from the bottom edge; the clip range is [`znear`, `zfar`] metres along z.
    """
    w, h = intrinsics.width, intrinsics.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * intrinsics.fx / w
    P[1, 1] = 2.0 * intrinsics.fy / h
    P[0, 2] = 1.0 - 2.0 * cx / w
    P[1, 2] = 2.0 * cy / h - 1.0
    P[2, 2] = (zfar + znear) / (znear - zfar)
    P[2, 3] = 2.0 * zfar * znear / (znear - zfar)
    P[3, 2] = -1.0
    return P


def _colour_atlas(corner_rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A texture that approximates per-corner colour interpolation under nearest-texel sampling.

    Parameters
    ----------
    corner_rgb : (m, 3, 3) uint8
        Per face, the colours of its three corners.

    Returns
    -------
    atlas : (h, w, 3) uint8
        One `_BLOCK` x `_BLOCK` block of texels per face, holding the corner colours interpolated
        at the texel centres (barycentric (i, j) / (_BLOCK - 1)).
    uv : (m, 3, 2) float64
        Per face corner, texture coordinates of its block's corner texel centres, so every sample
        of the face stays inside its own block (v runs upwards from the atlas's bottom row).
    """
    m, b = len(corner_rgb), _BLOCK
    per_row = _ATLAS_WIDTH // b
    rows = -(-m // per_row)
    i, j = np.meshgrid(np.arange(b), np.arange(b), indexing="xy")
    w1, w2 = i / (b - 1), j / (b - 1)
    w0 = 1.0 - w1 - w2
    weights = np.stack([w0, w1, w2], axis=-1)
    weights = np.clip(weights, 0.0, None)
    weights /= weights.sum(axis=-1, keepdims=True)
    atlas = np.zeros((rows * per_row, b, b, 3))
    atlas[:m] = (weights.reshape(b * b, 3) @ corner_rgb.astype(np.float64)).reshape(m, b, b, 3)
    atlas = atlas.reshape(rows, per_row, b, b, 3).transpose(0, 2, 1, 3, 4).reshape(rows * b, per_row * b, 3)
    face = np.arange(m)
    x0, y0 = (face % per_row) * b, (face // per_row) * b
    corner = np.array([[0.5, 0.5], [b - 0.5, 0.5], [0.5, b - 0.5]])
    px = np.stack([x0[:, None] + corner[None, :, 0], y0[:, None] + corner[None, :, 1]], axis=-1)
    height, width = atlas.shape[:2]
    uv = np.stack([px[..., 0] / width, 1.0 - px[..., 1] / height], axis=-1)
    return np.round(atlas).astype(np.uint8), uv


def _write_tga(path: Path, rgb: np.ndarray) -> None:
    """Write (h, w, 3) uint8 `rgb` as an uncompressed, top-left-origin TGA (which pybullet reads)."""
    h, w = rgb.shape[:2]
    header = struct.pack("<BBBHHBHHHHBB", 0, 0, 2, 0, 0, 0, 0, 0, w, h, 24, 0x20)
    path.write_bytes(header + np.ascontiguousarray(rgb[..., ::-1]).tobytes())


class TinyRenderer:
    """pybullet's TinyRenderer in its own DIRECT client.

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

    name = "tiny"

    def __init__(self, meshes: Sequence[RenderMesh], intrinsics: Intrinsics, lights: Sequence[Light] = (), *,
                 znear: float = 0.05, zfar: float = 30.0, threads: int = BAKE_THREADS) -> None:
        check_setup(intrinsics, znear, zfar)
        try:
            pybullet = import_pybullet()
        except ImportError as exc:
            raise RendererUnavailable(f"TinyRenderer is unavailable: pybullet is not installed ({exc}); "
                                      "pip install pybullet") from exc
        self._p = pybullet
        self.intrinsics = intrinsics
        self._znear, self._zfar = float(znear), float(zfar)
        self.baked = bake(meshes, lights, threads=threads)
        self._semantic, self._instance = label_tables(self.baked.groups)
        client = pybullet.connect(pybullet.DIRECT)
        if client < 0:
            raise RendererUnavailable("TinyRenderer is unavailable: pybullet could not open a DIRECT client")
        self._client = client
        P = opengl_projection(intrinsics, znear, zfar, intrinsics.cx, intrinsics.cy + 1.0)
        self._projection = P.T.ravel().tolist()
        # Index = body id + 1 (the mask holds -1 where nothing was drawn); value = label code.
        self._code_of_body = np.zeros(1, np.int64)
        if self.baked.n_faces:
            try:
                self._load(pybullet)
            except BaseException:
                self.close()
                raise

    def _load(self, pb) -> None:
        baked, cid = self.baked, self._client
        m = baked.n_faces
        atlas, uv = _colour_atlas(baked.colors[:, :3].reshape(m, 3, 3))
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "atlas.tga"
            _write_tga(path, atlas)
            texture = pb.loadTexture(str(path), physicsClientId=cid)
        if texture < 0:
            raise RendererUnavailable("TinyRenderer is unavailable: pybullet could not load the colour atlas texture")
        corners = baked.positions.reshape(m, 3, 3).astype(np.float64)
        codes = {}
        for group in np.unique(baked.face_group):
            faces = np.nonzero(baked.face_group == group)[0]
            for start in range(0, len(faces), _FACES_PER_BODY):
                chunk = faces[start:start + _FACES_PER_BODY]
                n = 3 * len(chunk)
                shape = pb.createVisualShape(pb.GEOM_MESH, vertices=corners[chunk].reshape(-1, 3).tolist(),
                                             indices=list(range(n)), uvs=uv[chunk].reshape(-1, 2).tolist(),
                                             physicsClientId=cid)
                body = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
                if shape < 0 or body < 0:
                    raise SensorsError(f"pybullet refused a visual mesh of {n} vertices (group {int(group)})")
                pb.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1], physicsClientId=cid)
                codes[body] = int(group) + 1
        self._code_of_body = np.zeros(max(codes) + 2, np.int64)
        for body, code in codes.items():
            self._code_of_body[body + 1] = code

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
        if self._client is None:
            raise SensorsError("tiny renderer: render() after close()")
        T = check_pose(T_world_camera)
        w, h = self.intrinsics.width, self.intrinsics.height
        view = np.linalg.inv(T @ CV_TO_GL)
        _, _, rgba, zbuf, seg = self._p.getCameraImage(
            w, h, viewMatrix=view.T.ravel().tolist(), projectionMatrix=self._projection, shadow=0,
            lightAmbientCoeff=1.0, lightDiffuseCoeff=0.0, lightSpecularCoeff=0.0,
            renderer=self._p.ER_TINY_RENDERER, physicsClientId=self._client)
        seg = np.asarray(seg, np.int64).reshape(h, w)
        hit = seg >= 0
        code = self._code_of_body[seg + 1]
        rgb = np.asarray(rgba, np.uint8).reshape(h, w, 4)[..., :3].copy()
        rgb[~hit] = 0
        zbuf = np.asarray(zbuf, np.float64).reshape(h, w)
        zn, zf = self._znear, self._zfar
        depth = np.where(hit, zf * zn / (zf - (zf - zn) * zbuf), 0.0).astype(np.float32)
        return RenderOutput(rgb, depth, self._semantic[code], self._instance[code])

    def close(self) -> None:
        """Disconnect the private pybullet client; idempotent."""
        if getattr(self, "_client", None) is not None:
            self._p.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self) -> TinyRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
