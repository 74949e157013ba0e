"""No ground truth reaches an exploration policy: a policy plugged in by its import path is handed its
odometry (drifted, not the true pose), the pipeline's map, its graph and its objects, and opens no
ground-truth file while it decides (every file open traced: tests/audit.py). That no agent module
imports ground truth is tests/simharness/agents/test_agents.py's audit, which covers these too."""

from __future__ import annotations

import os

import numpy as np
import pytest
from audit import traced_opens

from scenes.spec import preset
from sensors.camera import camera
from sensors.dataset import DatasetReader
from sg_pipeline.build import BuildConfig
from sg_pipeline.graph import SceneGraph
from sg_pipeline.poses import PosesConfig
from simharness.agents.exploration import ExploreSetup, Observation, SeenObject
from simharness.agents.frontier import FrontierExplorer
from simharness.agents.maps import AgentMap
from simharness.evaluation.exploration.loop import ExploreConfig
from simharness.evaluation.exploration.stage import explore_run
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.robot import RobotConfig

GROUND_TRUTH_FILES = ("categories.json", "scene.json", "scene.glb")
#: What the recording policy was handed, observation by observation.
_seen: list[dict] = []


class RecordingPolicy:
    """A user's policy (plugged in as ``module:Class``): the frontier policy, and what it was handed."""

    def __init__(self, setup: ExploreSetup) -> None:
        self.inner = FrontierExplorer(setup)

    def act(self, observation: Observation):
        with traced_opens() as opened:
            command = self.inner.act(observation)
        _seen.append({"pose": observation.pose.copy(), "T": observation.camera_pose.copy(),
                      "frames": observation.frames, "opened": list(opened), "fields": dict(vars(observation))})
        return command

    def report(self):
        return self.inner.report()


@pytest.fixture(scope="module")
def drifted(generated, tmp_path_factory):
    scene = generated.one(preset("tiny", seed=1))
    out = tmp_path_factory.mktemp("audit")
    render = RenderConfig(renderer="tiny", noise="drift", seed=1, robot=RobotConfig(fps=1.0))
    build = BuildConfig(segmenter="gt", noisy=True, poses=PosesConfig(mode="given"))
    _seen.clear()
    done = explore_run(scene, out, camera("femto-bolt", (128, 96)), render, build, f"{__name__}:RecordingPolicy",
                       ExploreConfig(max_frames=80, snapshot_every=20), threads=1)
    return out, done, list(_seen)


def test_a_policy_is_handed_its_odometry_and_opens_no_ground_truth(drifted):
    out, done, seen = drifted
    assert 30 < done.frames <= 80 and len(seen) > 5
    disk = DatasetReader(out / "dataset")
    true, odometry = disk.poses, disk.noisy_poses()
    for s in seen:
        assert np.allclose(s["T"], odometry[s["frames"] - 1], atol=1e-5)
        assert truth_opened(s["opened"]) == [], s["opened"]
    # The drift is real: late in the exploration the odometry is off the true pose.
    assert not np.allclose(seen[-1]["T"], true[seen[-1]["frames"] - 1], atol=1e-3)


def test_an_observation_holds_the_robots_own_data_only(drifted):
    _, _, seen = drifted
    fields = seen[-1]["fields"]
    plain = {k: v for k, v in fields.items() if not k.startswith("_")}
    assert set(plain) == {"pose", "camera_pose", "floor", "frames", "status", "floor_change"}
    assert all(isinstance(v, (np.ndarray, int, str, type(None))) for v in plain.values())
    obs = Observation(**fields)
    assert isinstance(obs.map(), AgentMap) and obs.map().source == "built"
    assert isinstance(obs.graph(), SceneGraph) and all(isinstance(o, SeenObject) for o in obs.objects())
    assert obs.objects() and all(o.lo.shape == o.hi.shape == (3,) for o in obs.objects())


def truth_opened(opened: list[str]) -> list[str]:
    """The ground-truth files among `opened`: label images, the label map, scene files."""
    return [p for p in opened if os.path.basename(p) in GROUND_TRUTH_FILES or f"{os.sep}semantic{os.sep}" in p
            or f"{os.sep}instance{os.sep}" in p]


def test_the_trace_catches_a_policy_reading_the_truth(drifted):
    out = drifted[0]
    with traced_opens() as opened:
        (out / "dataset" / "categories.json").read_bytes()
        (out / "dataset" / "instance" / "000003.png").read_bytes()
    assert [os.path.basename(p) for p in truth_opened(opened)] == ["categories.json", "000003.png"]
