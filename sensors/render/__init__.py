"""Off-screen renderers: pyrender through EGL or OSMesa, and pybullet's TinyRenderer."""

from sensors.render.base import Light, RenderMesh, RenderOutput, Renderer

__all__ = ["Light", "RenderMesh", "RenderOutput", "Renderer"]
