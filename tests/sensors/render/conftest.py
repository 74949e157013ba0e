"""The renderer tests' one way to draw: every backend in this process, but OSMesa (which claims the
process's OpenGL platform) in a subprocess of its own."""

import pytest

from sensors.render.pyrender_backend import EGLRenderer
from sensors.render.registry import available
from sensors.render.tiny import TinyRenderer


@pytest.fixture(scope="module")
def render_with(tmp_path_factory):
    """render_with(kind, meshes, K, lights, poses) -> outputs, in-process where the backend allows."""
    reasons = available()

    def render(kind, meshes, K, lights, poses):
        if reasons[kind] is not None:
            pytest.skip(f"{kind} cannot run here: {reasons[kind]}")
        if kind == "osmesa":
            from test_render import render_in_subprocess

            return render_in_subprocess(kind, meshes, K, lights, poses, tmp_path_factory.mktemp(kind))
        with {"egl": EGLRenderer, "tiny": TinyRenderer}[kind](meshes, K, lights) as r:
            assert r.name == kind
            return [r.render(T) for T in poses]

    return render
