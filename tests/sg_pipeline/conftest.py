"""What the pipeline's tests take from the harness, in the pipeline's own terms.

The pipeline reads dataset folders and talks to an LLM through its port; its tests need both, and
the harness makes them: the simulator renders the folders, its mocks answer as LLMs, its mock server
speaks the OpenAI protocol on loopback. This conftest is the one place the tests of `sg_pipeline`
reach into `simharness` (tests/test_architecture.py holds the test modules to that), so each
fixture hands over only what the pipeline itself knows: a folder path, an object with ``name`` and
``chat``, a server URL, arrays of poses.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from scenes import PRESETS, ApartmentSpec
from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.render.base import Renderer, RenderMesh
from sensors.render.registry import make_renderer


@pytest.fixture(scope="session")
def dataset_folder(rendered) -> Callable[..., Path]:
    """``dataset_folder(spec, size, *, renderer="egl", fps=1.0, seed=0, noise="none")``: the dataset
    folder of the apartment `spec` (an `ApartmentSpec`, or the name of one of `scenes.PRESETS`)
    rendered at `size` (width, height) pixels with the femto-bolt camera, `fps` frames a second along
    its tours, the tours and noise drawn from `seed`; `noise` a preset of `sensors.noise`. From the
    session's `rendered` cache (tests/conftest.py): rendered once for every test and worker asking
    alike. Tests only read it."""
    from simharness.sim.render_dataset import RenderConfig
    from simharness.sim.robot import RobotConfig

    def get(spec: ApartmentSpec | str, size: tuple[int, int], *, renderer: str = "egl", fps: float = 1.0,
            seed: int = 0, noise: str = "none") -> Path:
        spec = PRESETS[spec] if isinstance(spec, str) else spec
        return rendered.get(spec, size, RenderConfig(renderer=renderer, noise=noise, seed=seed,
                                                     robot=RobotConfig(fps=fps)))

    return get


@pytest.fixture(scope="session")
def ground_truth_meshes() -> Callable[[Scene], list[RenderMesh]]:
    """``ground_truth_meshes(scene)``: every mesh of `scene` in the world frame, as the renderer draws
    it, with its semantic and instance ids: the true surface a test scores the pipeline's map against."""
    from simharness.sim.scene_render import render_meshes

    return render_meshes


@pytest.fixture(scope="session")
def tour_poses() -> Callable[..., np.ndarray]:
    """``tour_poses(scene, *, fps, seed)``: (N, 4, 4) float64 ``T_world_camera`` of the simulated
    robot's tour of the first floor of `scene` at `fps` frames a second, planned from `seed`."""
    from simharness.sim.robot import RobotConfig
    from simharness.sim.trajectory import plan_tours
    from simharness.sim.world import World

    def poses(scene: Scene, *, fps: float, seed: int) -> np.ndarray:
        with World(scene) as world:
            return plan_tours(scene, world, RobotConfig(fps=fps), rng_or_seed=seed)[0].poses

    return poses


@pytest.fixture(scope="session")
def scene_renderer() -> Callable[[Scene, Intrinsics], Renderer]:
    """``scene_renderer(scene, intrinsics)``: an open renderer (the ``auto`` backend) of `scene`'s
    meshes under its room lamps and daylight; the caller closes it."""
    from simharness.sim.scene_render import render_meshes, room_lights

    def make(scene: Scene, intrinsics: Intrinsics) -> Renderer:
        return make_renderer("auto", render_meshes(scene), intrinsics, room_lights(scene))

    return make


@pytest.fixture(scope="session")
def ate_rmse() -> Callable[[np.ndarray, np.ndarray], float]:
    """``ate_rmse(est, gt)``: the absolute trajectory error (metres, RMSE after alignment) of the
    (N, 4, 4) float64 poses `est` against `gt`, as the harness scores a run's trajectory."""
    from simharness.evaluation.trajectory_metrics import trajectory_error

    return lambda est, gt: trajectory_error(est, gt).ate_rmse_m


@pytest.fixture
def prior_llm():
    """An LLM of the pipeline's port that answers from priors alone (the harness's ``prior`` mock)."""
    from simharness.llm.mocks.prior import PriorLLM

    return PriorLLM()


@pytest.fixture(scope="session")
def oracle_llm():
    """``oracle_llm({room_id: (label, description)})``: an LLM of the pipeline's port that knows the
    rooms it is given (the harness's ``oracle`` mock); a call about another room fails."""
    from simharness.llm.mocks.oracle import OracleLLM, RoomTruth

    return lambda truth: OracleLLM({room: RoomTruth(*answer) for room, answer in truth.items()})


@pytest.fixture(scope="session")
def mock_llm_server():
    """``with mock_llm_server(backend, *, api_key_env=None, **faults) as server``: an OpenAI-compatible server
    on a loopback port (``server.url``; ``server.stats`` counts what it answered) that answers with
    `backend` (an object with ``name`` and ``chat``), injecting the `faults` named as the fields of
    the harness's mock server's fault settings (``p_429=1.0``, ``latency_s=0.2``, ...)."""
    from simharness.llm.mock_server import FaultConfig, MockLLMServer

    @contextmanager
    def serve(backend, *, api_key_env: str | None = None, **faults) -> Iterator:
        with MockLLMServer(backend, FaultConfig(**faults), api_key_env=api_key_env) as server:
            yield server

    return serve
