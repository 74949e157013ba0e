"""Every entry of every backend registry is made and keeps its contract (Gymnasium's check_env habit).

`REGISTRIES` lists one registry per backend kind; the entries are read from the registries
themselves, so a new entry is checked without touching this file, and an entry taking a parameter
(onnx:PATH, replay:PATH, openai:MODEL, an endpoint URL) is checked with a real one. Each entry is
made (or says why it cannot be here, e.g. an OpenGL platform without its library), passes
``isinstance`` against its runtime-checkable Protocol, and one call of its main method on a tiny
input gives what the Protocol promises. `conforms` is the checker; it is shown to fail on a
broken entry. The CLI side, a typo of each kind getting "did you mean" and exit 2, closes the file.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scenes.io import read_scene
from sensors.camera import Intrinsics, camera
from sensors.detector import DETECTOR_PRESETS, Detection, detect
from sensors.noise import DEPTH_MODELS, NOISE_PRESETS, DepthModel, NoiseConfig
from sensors.render.base import Renderer
from sensors.render.registry import RENDERERS
from sg_pipeline.descriptors.base import Descriptor
from sg_pipeline.descriptors.registry import DESCRIPTORS, make_descriptor
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message
from sg_pipeline.segmentation.base import Mask, Segmenter
from sg_pipeline.segmentation.registry import SEGMENTERS, make_segmenter
from simharness.agents.exploration import ExplorationPolicy, ExploreSetup, Observation
from simharness.agents.explorers import EXPLORERS, make_explorer
from simharness.interop.dataset_common import DatasetFormat, ExportSummary
from simharness.interop.datasets import DATASET_FORMATS
from simharness.interop.ground_truth import GT_FORMATS, GroundTruthFormat
from simharness.interop.imports import PRED_FORMATS, PredictionFormat
from simharness.llm.backends import BACKENDS, LLMOptions, make_llm
from simharness.agents.protocol import TaskAgent
from simharness.agents.registry import AGENTS
from simharness.suites.executors import EXECUTORS, Executor, Outcome, make_executor

ROOT = Path(__file__).resolve().parents[1]

#: One registry per backend kind: the names the CLI and the configs take. The renderer's ``auto``
#: is no backend of its own but the first of these that starts (each is checked).
REGISTRIES: dict[str, Any] = {
    "renderer": RENDERERS, "noise preset": NOISE_PRESETS, "depth model": DEPTH_MODELS,
    "detector preset": DETECTOR_PRESETS, "segmenter": SEGMENTERS, "descriptor": DESCRIPTORS,
    "LLM backend": BACKENDS, "executor": EXECUTORS, "dataset format": DATASET_FORMATS,
    "ground-truth format": GT_FORMATS, "prediction format": PRED_FORMATS, "task agent": AGENTS,
    "exploration policy": EXPLORERS,
}
ENTRIES = [(kind, name) for kind, registry in REGISTRIES.items() for name in registry]


class Unavailable(Exception):
    """An entry that cannot run on this machine; the message says why."""


def conforms(kind: str, name: str, made: object, protocol: type, call: Callable[[Any], Any],
             expect: Callable[[Any], str | None]) -> Any:
    """Check one made entry: it is a `protocol`, and `call` on it gives an output `expect` passes
    (`expect` returns what is wrong, or None). Returns the output."""
    assert isinstance(made, protocol), (f"{kind} {name!r}: a {type(made).__name__} does not satisfy "
                                        f"{protocol.__name__} (missing {_missing(made, protocol)})")
    out = call(made)
    problem = expect(out)
    assert problem is None, f"{kind} {name!r}: {problem}"
    return out


def _missing(made: object, protocol: type) -> str:
    wanted = [a for a in dir(protocol) if not a.startswith("_")] + list(getattr(protocol, "__annotations__", {}))
    return ", ".join(sorted({a for a in wanted if not hasattr(made, a)})) or "nothing by name"


def _array(x: Any, shape: tuple, dtype: Any, what: str) -> str | None:
    if not isinstance(x, np.ndarray) or x.shape != shape or x.dtype != np.dtype(dtype):
        got = f"{x.dtype} {x.shape}" if isinstance(x, np.ndarray) else type(x).__name__
        return f"{what} is {got}; expected {np.dtype(dtype)} {shape}"
    return None


def _first(*problems: str | None) -> str | None:
    return next((p for p in problems if p), None)


# --- the tiny inputs: a real tiny apartment rendered with TinyRenderer, with simulated detections ---

@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> dict:
    from scenes import generate
    from scenes.io import write_scene
    from scenes.spec import PRESETS
    from simharness.sim.render_dataset import RenderConfig, render_dataset
    from simharness.sim.robot import RobotConfig

    root = tmp_path_factory.mktemp("registries")
    scene = generate(PRESETS["tiny"])
    write_scene(scene, root / "scene")
    render_dataset(scene, root / "dataset", camera("femto-bolt", (32, 24)),
                   RenderConfig(renderer="tiny", noise="detector-good", seed=1, robot=RobotConfig(fps=0.25)))
    return {"root": root, "scene": root / "scene", "dataset": root / "dataset"}


SMALL = Intrinsics(32, 24, 20.0, 20.0, 15.5, 11.5, depth_min=0.3, depth_max=8.0)


def _tour(n: int) -> np.ndarray:
    poses = np.repeat(np.eye(4)[None], n, axis=0)
    poses[:, 0, 3] = np.arange(n) * 0.2
    return poses


# --- one check per kind: make the entry, call its main method once, say what is wrong ---

#: A child process per render backend: EGL and OSMesa cannot share a process (DEVELOPERS.md).
RENDER_CHILD = """
import json, sys
import numpy as np
from sensors.camera import Intrinsics
from sensors.errors import RendererUnavailable
from sensors.render.base import Renderer, RenderMesh
from sensors.render.registry import make_renderer
mesh = RenderMesh("probe", np.array([[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]]),
                  np.array([[0, 2, 1]]), np.full((3, 4), 200, np.uint8), 7, 9)
try:
    r = make_renderer(sys.argv[1], [mesh], Intrinsics(16, 16, 8.0, 8.0, 7.5, 7.5))
except RendererUnavailable as e:
    print(json.dumps({"unavailable": str(e)}))
    raise SystemExit(0)
out = r.render(np.eye(4))
r.close()
arrays = {k: [getattr(out, k).dtype.str, list(getattr(out, k).shape)] for k in ("rgb", "depth", "semantic", "instance")}
print(json.dumps({"renderer": r.name, "protocol": isinstance(r, Renderer), "arrays": arrays,
                  "centre": [int(out.semantic[8, 8]), int(out.instance[8, 8]), round(float(out.depth[8, 8]), 3)]}))
"""


def check_renderer(name: str, tiny: dict) -> None:
    proc = subprocess.run([sys.executable, "-c", RENDER_CHILD, name], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    facts = json.loads(proc.stdout.strip().splitlines()[-1])
    if "unavailable" in facts:
        raise Unavailable(facts["unavailable"])
    want = {"rgb": ["|u1", [16, 16, 3]], "depth": ["<f4", [16, 16]], "semantic": ["<u2", [16, 16]],
            "instance": ["<u2", [16, 16]]}
    assert facts["protocol"], f"renderer {name!r}: {facts['renderer']} does not satisfy Renderer"
    assert facts["arrays"] == want, f"renderer {name!r}: images {facts['arrays']}, expected {want}"
    assert facts["centre"] == [7, 9, 2.0], f"renderer {name!r}: the triangle's centre pixel is {facts['centre']}"


def check_noise_preset(name: str, tiny: dict) -> None:
    rng = np.random.default_rng(0)

    def call(cfg: NoiseConfig) -> list:
        return [cfg.depth and cfg.depth.apply(np.full((24, 32), 2.0, np.float32), SMALL, rng),
                cfg.rgb and cfg.rgb.apply(np.full((24, 32, 3), 100, np.uint8), rng),
                cfg.odometry and cfg.odometry.apply(_tour(5), rng)]

    def expect(out: list) -> str | None:
        depth, rgb, poses = out
        return _first(depth is not None and _array(depth, (24, 32), np.float32, "noisy depth"),
                      rgb is not None and _array(rgb, (24, 32, 3), np.uint8, "noisy rgb"),
                      poses is not None and _array(poses, (5, 4, 4), np.float64, "drifted poses"))

    cfg = NOISE_PRESETS[name]
    conforms("noise preset", name, cfg, NoiseConfig, call, expect)
    if cfg.detector is not None:
        check_detector(cfg.detector, f"noise preset {name!r}")


def check_depth_model(name: str, tiny: dict) -> None:
    z = np.full((24, 32), 2.0)
    valid = np.ones((24, 32), bool)
    gauss = np.zeros((24, 32))  # no noise drawn: the model must measure the true depth

    def expect(out: tuple) -> str | None:
        if not (isinstance(out, tuple) and len(out) == 2):
            return f"measure gave {type(out).__name__}; expected (noisy depth, valid)"
        noisy, still = out
        return _first(_array(noisy, (24, 32), np.float64, "noisy depth"), _array(still, (24, 32), bool, "valid"),
                      None if still.all() and np.abs(noisy - 2.0).max() < 0.01
                      else "with no noise drawn it does not measure 2 m at 2 m")

    conforms("depth model", name, DEPTH_MODELS[name](), DepthModel,
             lambda m: m.measure(z, valid, gauss, SMALL), expect)


def check_detector(config, what: str) -> None:
    semantic = np.zeros((24, 32), np.uint16)
    instance = np.zeros((24, 32), np.uint16)
    semantic[4:20, 4:16], instance[4:20, 4:16] = 5, 1
    dets = detect(semantic, instance, config, np.random.default_rng(0), categories=[5, 6])
    assert isinstance(dets, list) and all(isinstance(d, Detection) for d in dets), what
    assert all(d.mask.shape == (24, 32) and d.mask.dtype == bool and d.category in (5, 6) for d in dets), what


def check_detector_preset(name: str, tiny: dict) -> None:
    check_detector(DETECTOR_PRESETS[name], f"detector preset {name!r}")


def yolo_model(path: Path) -> Path:
    """A YOLOv8-seg-layout model with constant outputs: one chair box whose mask is the whole box."""
    from onnx_models import constant_model

    det = np.array([[320, 320, 400, 400, 0.9, 1.0]], np.float32).T[None]  # cx, cy, w, h, chair, one coefficient
    protos = np.full((1, 1, 160, 160), 10.0, np.float32)
    return constant_model(path, [det, protos], metadata={"names": "{0: 'chair'}"})


def encoder_model(path: Path) -> Path:
    """An image encoder: the mean colour of a 16x16 input times a fixed (3, 8) matrix."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    W = np.random.default_rng(0).normal(size=(3, 8)).astype(np.float32)
    nodes = [helper.make_node("ReduceMean", ["pixels"], ["mean"], axes=[2, 3], keepdims=0),
             helper.make_node("MatMul", ["mean", "W"], ["embedding"])]
    graph = helper.make_graph(nodes, "encoder", [helper.make_tensor_value_info("pixels", TensorProto.FLOAT,
                                                                               [1, 3, 16, 16])],
                              [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, [1, 8])],
                              [numpy_helper.from_array(W, "W")])
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8), str(path))
    return path


def check_segmenter(name: str, tiny: dict) -> None:
    from sensors.dataset import DatasetReader

    reader = DatasetReader(tiny["dataset"])
    spec = f"onnx:{yolo_model(tiny['root'] / 'yolo.onnx')}" if name == "onnx:" else name
    segmenter = make_segmenter(spec, reader if SEGMENTERS[name].needs_dataset else None)
    frames = [reader.frame(i) for i in range(len(reader))]

    def expect(masks: list) -> str | None:
        if not masks or not all(isinstance(m, Mask) for m in masks):
            return f"segment gave {masks!r:.80}; expected a non-empty list of Mask over the tour"
        return _first(*(_array(m.mask, (24, 32), bool, "a mask") for m in masks),
                      *(None if m.label in segmenter.class_names else f"label {m.label!r} is no class name"
                        for m in masks))

    conforms("segmenter", name, segmenter, Segmenter, lambda s: [m for f in frames for m in s.segment(f)], expect)


def check_descriptor(name: str, tiny: dict) -> None:
    spec = f"onnx:{encoder_model(tiny['root'] / 'encoder.onnx')}" if name == "onnx" else name
    descriptor = make_descriptor(spec)
    crop = np.random.default_rng(0).integers(0, 256, (20, 12, 3), dtype=np.uint8)

    def expect(v: Any) -> str | None:
        return _first(_array(v, (descriptor.dim,), np.float32, "the descriptor"),
                      None if abs(float(np.linalg.norm(v)) - 1.0) < 1e-5 else f"norm {np.linalg.norm(v)}, not 1")

    conforms("descriptor", name, descriptor, Descriptor, lambda d: d.describe(crop), expect)


def check_llm(name: str, tiny: dict) -> None:
    from simharness.llm.mock_server import MockLLMServer
    from simharness.llm.mocks import PriorLLM, RecordingLLM, RoomTruth

    request = ChatRequest((Message("system", "You label rooms."),
                           Message("user", "Room R1 holds: a bed, a wardrobe. Which room type is it? Choose one "
                                           "of: bedroom, kitchen. Answer with the room type only.")),
                          template="room_classify@1")
    options = LLMOptions(model="prior", api_key_env=None, timeout_s=10.0, max_retries=1)
    expect = (lambda r: None if isinstance(r, ChatResponse) and isinstance(r.text, str) and r.text
              else f"chat gave {r!r:.80}; expected a ChatResponse with text")
    if name == "https":
        made = make_llm("https://127.0.0.1:9/v1", options)
        assert isinstance(made, LLM), f"LLM backend 'https': a {type(made).__name__} is not an LLM"
        raise Unavailable("made and an LLM; no TLS endpoint on loopback to call (http's client is the same and is "
                          "called)")
    if name == "replay":
        RecordingLLM(PriorLLM(), tiny["root"] / "recording.jsonl").chat(request)
    with MockLLMServer(PriorLLM()) as server:
        spec = {"replay": f"replay:{tiny['root'] / 'recording.jsonl'}", "openai": "openai:prior",
                "http": server.url}.get(name, name)
        made = make_llm(spec, LLMOptions(**{**options.__dict__, "base_url": server.url}),
                        truth={"R1": RoomTruth("bedroom", "A bedroom.")})
        conforms("LLM backend", name, made, LLM, lambda llm: llm.chat(request), expect)


def check_executor(name: str, tiny: dict) -> None:
    try:
        executor = make_executor(name, workers=1)
    except Exception as e:  # noqa: BLE001 - an optional dependency (Ray) not installed here
        if type(e).__name__ == "RayUnavailable":
            raise Unavailable(str(e)) from None
        raise

    def expect(outcomes: list) -> str | None:
        got = sorted((o.index, o.value, o.error) for o in outcomes if isinstance(o, Outcome))
        return None if got == [(0, 2, None), (1, 3, None)] else f"map gave {outcomes!r:.120}"

    # A function Ray's workers can import (a test module's own they cannot).
    conforms("executor", name, executor, Executor, lambda e: list(e.map(math.isqrt, [4, 9])), expect)


def check_dataset_format(name: str, tiny: dict) -> None:
    from sensors.dataset import DatasetReader

    reader = DatasetReader(tiny["dataset"])
    out = tiny["root"] / f"export-{name}"
    out.mkdir()
    expect = (lambda s: None if isinstance(s, ExportSummary) and s.frames == len(reader) and s.out.is_dir()
              else f"export gave {s!r:.120}; expected {len(reader)} frames in a folder")
    conforms("dataset format", name, DATASET_FORMATS[name], DatasetFormat,
             lambda f: f.export(reader, out, sequence="tiny"), expect)


def check_gt_format(name: str, tiny: dict) -> None:
    scene = read_scene(tiny["scene"])
    path = tiny["root"] / f"gt-{name}" / "truth"
    path.parent.mkdir()
    expect = (lambda paths: None if paths and all(Path(p).exists() for p in paths) and path in paths
              else f"write gave {paths!r}; expected the paths it wrote, {path} first among them")
    conforms("ground-truth format", name, GT_FORMATS[name], GroundTruthFormat, lambda f: f.write(scene, path), expect)


def check_prediction_format(name: str, tiny: dict) -> None:
    from sg_pipeline.spark_export import export_spark
    from scenes.io import read_scene_doc
    from simharness.evaluation.gt_graph import gt_graph

    graph = gt_graph(read_scene_doc(tiny["scene"] / "scene.json"))
    work = tiny["root"] / f"pred-{name}"
    work.mkdir()
    if name == "graph":
        pred = work / "graph.json"
        graph.write(pred)
    elif name == "spark":
        pred = work / "spark.json"
        export_spark(graph, pred)
    else:
        pred = work / "objects.json"
        pred.write_text(json.dumps({"schema": "simharness.objects/1", "objects": [
            {"class": "chair", "aabb": [[0, 0, 0], [0.5, 0.5, 0.9]]}]}))
    (work / "import").mkdir()
    expect = (lambda out: None if isinstance(out, tuple) and Path(out[0]).name == "graph.json" and Path(out[0]).exists()
              and isinstance(out[1], dict) else f"graph_json gave {out!r:.120}; expected (a graph.json, a report)")
    conforms("prediction format", name, PRED_FORMATS[name], PredictionFormat,
             lambda f: f.graph_json(pred, work / "import", {}), expect)


def check_task_agent(name: str, tiny: dict) -> None:
    from scenes.io import read_scene_doc
    from simharness.agents.protocol import AgentSetup, Task
    from simharness.evaluation.gt_graph import gt_graph
    from simharness.evaluation.tasks.maps import oracle_map
    from simharness.llm.mocks.search_oracle import SearchOracleLLM
    from simharness.sim.actions import ACTIONS
    from simharness.sim.nav_env import ApartmentNavEnv

    scene = read_scene(tiny["scene"])
    doc = read_scene_doc(tiny["scene"] / "scene.json")
    room = scene.rooms[0]
    env = ApartmentNavEnv(scene, observations=AGENTS[name].observations, size=(32, 24))
    try:
        setup = AgentSetup(gt_graph(doc), oracle_map(env.world), SearchOracleLLM({"Go there.": {"nodes": [room.id]}}),
                           env.robot, env.intrinsics)
        obs, info = env.reset(seed=0, options={"goal": "Go there."})

        def episode(agent):
            agent.reset(Task("Go there."))
            return agent.act(obs, info), agent.report()

        expect = (lambda out: None if isinstance(out[0], int) and 0 <= out[0] < len(ACTIONS) and
                  out[1].answer == (room.id,) else f"act and report gave {out!r:.160}; expected an action id and "
                                                   f"the answer {room.id}")
        conforms("task agent", name, AGENTS[name](setup), TaskAgent, episode, expect)
    finally:
        env.close()


def check_exploration_policy(name: str, tiny: dict) -> None:
    from sg_pipeline.free_map import FloorGrid
    from sg_pipeline.graph import SceneGraph
    from simharness.agents.maps import FREE, OCCUPIED, UNKNOWN, AgentMap
    from simharness.sim.commands import COMMANDS
    from simharness.sim.robot import RobotConfig, T_world_camera

    # A 4 x 3 m room seen free, walled on three sides, unknown through the fourth.
    states = np.full((80, 120), UNKNOWN, np.int8)
    states[10:70, 10:90] = FREE
    states[8:10, 8:92] = states[70:72, 8:92] = states[8:72, 8:10] = OCCUPIED
    grid = FloorGrid(0, 0.0, np.zeros(2), 0.05, states, (0.1, 1.4))
    robot = RobotConfig(fps=1.0)
    pose = np.array([2.5, 2.0, 0.0])
    obs = Observation(pose, T_world_camera(*pose, 0.0, robot), 0, 1, "start", None,
                      lambda: AgentMap((grid,), "built"), SceneGraph, lambda: [])
    setup = ExploreSetup(robot, SMALL, seed=1)
    expect = (lambda cmds: None if all(isinstance(c, COMMANDS) for c in cmds)
              else f"act gave {cmds!r:.160}; expected commands of simharness.sim.commands")
    conforms("exploration policy", name, make_explorer(name, setup), ExplorationPolicy,
             lambda p: [p.act(obs) for _ in range(3)], expect)


CHECKS: dict[str, Callable[[str, dict], None]] = {
    "renderer": check_renderer, "noise preset": check_noise_preset, "depth model": check_depth_model,
    "detector preset": check_detector_preset, "segmenter": check_segmenter, "descriptor": check_descriptor,
    "LLM backend": check_llm, "executor": check_executor, "dataset format": check_dataset_format,
    "ground-truth format": check_gt_format, "prediction format": check_prediction_format,
    "task agent": check_task_agent,
    "exploration policy": check_exploration_policy,
}


def test_every_kind_has_its_check():
    assert set(CHECKS) == set(REGISTRIES)
    assert len(ENTRIES) >= 30 and all(REGISTRIES[k] for k in REGISTRIES)


@pytest.mark.parametrize(("kind", "name"), ENTRIES, ids=[f"{k}:{n}" for k, n in ENTRIES])
def test_every_entry_of_every_registry_keeps_its_contract(kind, name, tiny):
    try:
        CHECKS[kind](name, tiny)
    except Unavailable as why:
        pytest.skip(f"{kind} {name!r} is unavailable here: {why}")


# --- the checker fails on a broken entry ---

class NoDescribe:
    """A descriptor that forgot its main method."""

    name, dim = "broken@1", 4


class WrongShape:
    """A descriptor whose vectors are not (dim,) unit vectors."""

    name, dim = "broken@2", 4

    def describe(self, crop: np.ndarray) -> np.ndarray:
        return np.ones((2, 2), np.float64)


def test_the_checker_fails_on_broken_entries(monkeypatch, tiny):
    monkeypatch.setitem(DESCRIPTORS, "nodescribe", lambda arg: NoDescribe())
    monkeypatch.setitem(DESCRIPTORS, "wrongshape", lambda arg: WrongShape())
    with pytest.raises(AssertionError, match=r"descriptor 'nodescribe': a NoDescribe does not satisfy Descriptor "
                                             r"\(missing describe\)"):
        check_descriptor("nodescribe", tiny)
    with pytest.raises(AssertionError, match=r"descriptor 'wrongshape': the descriptor is float64 \(2, 2\); "
                                             r"expected float32 \(4,\)"):
        check_descriptor("wrongshape", tiny)
    monkeypatch.setitem(EXECUTORS, "sloppy", lambda workers, address: SloppyExecutor())
    with pytest.raises(AssertionError, match=r"executor 'sloppy': map gave \[Outcome\(index=0, value=2, "):
        check_executor("sloppy", tiny)


class SloppyExecutor:
    """An executor that drops an item."""

    name = "sloppy"

    def map(self, fn, items, *, cpus: float = 1.0):
        yield Outcome(0, fn(items[0]))


# --- a typo of any backend name on the command line: exit 2, "did you mean", no traceback ---

TYPOS = [
    (["render", "--seed", "1", "--renderer", "elg"], "Did you mean 'egl'?"),
    (["render", "--seed", "1", "--noise", "realistc"], "Did you mean 'realistic'?"),
    (["build", "DATASET", "--segmenter", "detecter"], "Did you mean 'detector'?"),
    (["build", "DATASET", "--segmenter", "gt", "--descriptor", "bultin"], "Did you mean 'builtin'?"),
    (["build", "DATASET", "--segmenter", "gt", "--llm", "priro"], "Did you mean 'prior'?"),
    (["benchmark", "--seeds", "1", "--executor", "rya"], "Did you mean 'ray'?"),
    (["export-dataset", "DATASET", "--format", "scanet"], "Did you mean 'scannet'?"),
    (["export-gt", "SCENE", "--format", "hydra-room"], "Did you mean 'hydra-rooms'?"),
    (["score", "--gt", "SCENE", "--pred", "GRAPH", "--pred-format", "sprak"], "Did you mean 'spark'?"),
    (["eval-tasks", "--graph", "GRAPH", "--agent", "grpah"], "Did you mean 'graph'?"),
    (["explore", "--seed", "1", "--policy", "frontlier"], "Did you mean 'frontier'?"),
]


@pytest.mark.parametrize(("argv", "message"), TYPOS, ids=[" ".join(a[-2:]) for a, _ in TYPOS])
def test_a_typo_of_a_backend_name_gets_did_you_mean_and_exit_2(argv, message, tiny, capsys):
    from simharness.cli import main

    paths = {"DATASET": str(tiny["dataset"]), "SCENE": str(tiny["scene"]), "GRAPH": str(tiny["root"] / "none.json")}
    argv = [paths.get(a, a) for a in argv] + ["--out", str(tiny["root"] / f"typo-{argv[0]}-{len(argv)}")]
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own usage errors
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err


# --- one "did you mean" and one atomic writer per package, no copies ---

#: The modules that may call difflib: each package's one "did you mean" (sg_pipeline and simharness
#: re-export sensors'), and the LLM answer parser, whose fuzzy match is of labels in free text, no name lookup.
DIFFLIB_USERS = {"scenes/errors.py", "sensors/errors.py", "prompts/templates_io.py", "sg_pipeline/llm/parsing.py"}
#: The modules that may rename into place: each package's one atomic file writer (sg_pipeline writes
#: through sensors', simharness through scenes'), and simharness's one publisher of whole folders.
RENAMERS = {"scenes/io.py", "sensors/dataset.py", "simharness/outdir.py"}


def helper_uses(source: str) -> set[str]:
    """Which of difflib and a rename into place (os.replace, os.rename) `source` uses."""
    import ast

    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            found |= {"difflib"} & {n.split(".")[0] for n in names}
        elif isinstance(node, ast.Attribute) and node.attr in ("replace", "rename") and \
                isinstance(node.value, ast.Name) and node.value.id == "os":
            found.add("rename")
    return found


def test_one_did_you_mean_and_one_atomic_writer_per_package():
    found = {"difflib": set(), "rename": set()}
    for package in ("scenes", "sensors", "prompts", "sg_pipeline", "simharness"):
        for path in sorted((ROOT / package).rglob("*.py")):
            for use in helper_uses(path.read_text()):
                found[use].add(path.relative_to(ROOT).as_posix())
    assert found["difflib"] <= DIFFLIB_USERS, found["difflib"] - DIFFLIB_USERS
    assert found["rename"] <= RENAMERS, found["rename"] - RENAMERS


def test_the_copy_check_catches_a_copy():
    assert helper_uses("import difflib\nclose = difflib.get_close_matches('x', ['y'])") == {"difflib"}
    assert helper_uses("from difflib import get_close_matches") == {"difflib"}
    assert helper_uses("import os\nos.replace(tmp, path)") == {"rename"}
    assert helper_uses("text.replace('a', 'b')\nfrom scenes.io import atomic_write") == set()
