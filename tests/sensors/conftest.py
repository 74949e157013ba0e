"""What the sensors' tests take from the harness: a generated scene as the renderer's input.

The renderers draw `RenderMesh`es under `Light`s; turning a scene into those is the simulator's
work. This conftest is the one place the tests of `sensors` reach into `simharness` for it
(tests/test_architecture.py holds the test modules to that).
"""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def scene_meshes():
    """``scene_meshes(scene)``: every mesh of a `scenes` scene in the world frame as a `RenderMesh`,
    with its semantic and instance ids and its material's texture."""
    from simharness.sim.scene_render import render_meshes

    return render_meshes


@pytest.fixture(scope="session")
def scene_lights():
    """``scene_lights(scene)``: the `Light`s of a scene: a lamp per room, daylight per window."""
    from simharness.sim.scene_render import room_lights

    return room_lights


@pytest.fixture(scope="session")
def material_texture():
    """``material_texture(name)``: the `Texture` of a material of `scenes.materials`, None for a plain
    one; an unknown name raises `scenes.errors.UnknownNameError`."""
    from simharness.sim.scene_render import texture

    return texture
