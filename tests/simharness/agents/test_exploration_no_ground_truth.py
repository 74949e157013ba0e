"""No ground truth reaches an exploration policy: the agents import none of it, and a policy plugged
in by its import path is handed its odometry (drifted, not the true pose), the pipeline's map, its
graph and its objects, and opens no ground-truth file while it decides (every file open traced, as
in tests/sg_pipeline/test_no_ground_truth.py)."""

from __future__ import annotations

import ast
import os
import sys
from pathlib import Path

import numpy as np
import pytest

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

ROOT = Path(__file__).resolve().parents[3]
#: What an agent may import of the simulator: the actions and commands it gives, and its own body.
SIM_ALLOWED = {"simharness.sim.actions", "simharness.sim.commands", "simharness.sim.robot"}
GROUND_TRUTH_FILES = ("categories.json", "scene.json", "scene.glb")


def truth_imports(path: str, source: str) -> list[str]:
    """``path:line module`` of every import in `source` that reaches ground truth."""
    out = []
    for node in ast.walk(ast.parse(source)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            bad = (name.split(".")[0] == "scenes" or name.startswith("simharness.evaluation")
                   or name == "sg_pipeline.segmentation.gt"
                   or (name.startswith("simharness.sim") and name not in SIM_ALLOWED))
            if bad:
                out.append(f"{path}:{node.lineno} {name}")
    return out


def test_no_agent_module_imports_ground_truth():
    found = []
    for path in sorted((ROOT / "simharness" / "agents").rglob("*.py")):
        found += truth_imports(path.relative_to(ROOT).as_posix(), path.read_text())
    assert found == []


def test_the_import_audit_catches_the_world_and_the_scene():
    source = "import numpy\nfrom simharness.sim.world import World\nfrom simharness.sim.commands import Turn\n" \
             "import scenes.model\nfrom simharness.evaluation.scoring import score\n"
    assert truth_imports("x.py", source) == ["x.py:2 simharness.sim.world", "x.py:4 scenes.model",
                                             "x.py:5 simharness.evaluation.scoring"]


_seen: list[dict] = []
_opened: list[str] | None = None


def _record_open(event: str, args: tuple) -> None:
    if event == "open" and _opened is not None and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.path.abspath(os.fsdecode(args[0])))


class RecordingPolicy:
    """A user's policy (plugged in as ``module:Class``): the frontier policy, and what it was handed."""

    def __init__(self, setup: ExploreSetup) -> None:
        self.inner = FrontierExplorer(setup)

    def act(self, observation: Observation):
        global _opened
        _opened = []
        try:
            command = self.inner.act(observation)
        finally:
            opened, _opened = _opened, None
        _seen.append({"pose": observation.pose.copy(), "T": observation.camera_pose.copy(),
                      "frames": observation.frames, "opened": opened, "fields": dict(vars(observation))})
        return command

    def report(self):
        return self.inner.report()


@pytest.fixture(scope="module")
def drifted(generated, tmp_path_factory):
    sys.addaudithook(_record_open)  # switched on only inside a policy's act()
    scene = generated.one(preset("tiny", seed=1))
    out = tmp_path_factory.mktemp("audit")
    render = RenderConfig(renderer="tiny", noise="drift", seed=1, robot=RobotConfig(fps=1.0))
    build = BuildConfig(segmenter="gt", noisy=True, poses=PosesConfig(mode="given"))
    _seen.clear()
    done = explore_run(scene, out, camera("femto-bolt", (128, 96)), render, build, f"{__name__}:RecordingPolicy",
                       ExploreConfig(max_frames=80, snapshot_every=20), writer_threads=0)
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
    global _opened
    out = drifted[0]
    _opened = []
    try:
        (out / "dataset" / "categories.json").read_bytes()
        (out / "dataset" / "instance" / "000003.png").read_bytes()
    finally:
        opened, _opened = _opened, None
    assert [os.path.basename(p) for p in truth_opened(opened)] == ["categories.json", "000003.png"]
