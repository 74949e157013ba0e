"""The task study on graphs already built: every episode executed in every arm, and scored.

An arm is a scene graph on a map, searched by an LLM: the ground-truth graph on the ground-truth
(oracle) map, the ground-truth graph on the built map, the built graph on the built map (`ARMS`),
each with the chosen LLM and with the search oracle, so that the gap from the oracle arm to the
built one splits into its causes (the map, the graph, the search). Each episode is run through
`simharness.sim.nav_env.ApartmentNavEnv`: reset at its start with its goal's text, the agent asked
for an action a step with the observations it named (no ground truth), until it stops or the step
budget runs out; the true trajectory is recorded by the harness and scored
(`simharness.evaluation.tasks.score`).

Scenes run one after another or on `TaskStudyConfig.threads` threads at once (each with its own
world); rows come out in scene, arm, LLM and episode order either way, so the results are the same
bytes.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from scenes.model import Scene
from sensors.camera import camera as camera_preset
from sg_pipeline.graph import SceneGraph
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse
from sg_pipeline.search import SearchConfig
from simharness.agents.maps import AgentMap
from simharness.agents.protocol import AgentSetup, Task
from simharness.agents.registry import agent_factory, make_agent
from simharness.errors import UsageError, check_range
from simharness.evaluation.queries.generate import shortest_path
from simharness.evaluation.queries.score import Resolver
from simharness.evaluation.gt_graph import room_adjacency
from simharness.evaluation.tasks.episodes import EpisodeConfig, EpisodeSet, make_episodes
from simharness.evaluation.tasks.maps import oracle_map
from simharness.evaluation.tasks.score import Outcome, TaskTruth, score_episode
from simharness.evaluation.tasks.targets import Visibility
from simharness.sim.actions import STOP
from simharness.sim.geodesic import Geodesic
from simharness.sim.nav_env import ApartmentNavEnv
from simharness.sim.raycast import InstanceRays
from simharness.sim.robot import RobotConfig

#: (graph, map) of each arm, by name.
ARMS: dict[str, tuple[str, str]] = {"gt-graph/oracle-map": ("gt", "oracle"), "gt-graph/built-map": ("gt", "built"),
                                    "built-graph/built-map": ("built", "built")}
#: The arm with every oracle: ground-truth graph, ground-truth map, the search oracle.
ORACLE_ARM = "gt-graph/oracle-map/oracle"


@dataclass(frozen=True)
class TaskStudyConfig:
    """Settings of the task study.

    Attributes
    ----------
    episodes : EpisodeConfig
        How episodes are made and scored.
    agent : str
        The agent: a name of `simharness.agents.registry.AGENTS`, or ``module:Class``.
    arms : tuple of str
        (Graph, map) arms to run (`ARMS`); those a scene lacks the graph or map of are left out.
    oracle : bool
        Also run every arm with the search oracle (ground-truth answers) beside the chosen LLM.
    noise : str
        Sensor noise of the robot (a noise preset or spec): odometry drift reaches the agent's pose.
    max_search_steps : int
        LLM calls per search.
    max_tokens : int
        Prompt and completion tokens per search.
    temperature : float
        Sampling temperature of the search.
    threads : int
        Scenes run at once.
    """

    episodes: EpisodeConfig = field(default_factory=EpisodeConfig)
    agent: str = "graph"
    arms: tuple[str, ...] = tuple(ARMS)
    oracle: bool = True
    noise: str = "none"
    max_search_steps: int = 8
    max_tokens: int = 60000
    temperature: float = 0.1
    threads: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "arms", tuple(self.arms))
        bad = [a for a in self.arms if a not in ARMS]
        if bad or not self.arms:
            raise UsageError(f"arms {list(self.arms)}: {bad[0] if bad else 'none'!r} is no arm; known: "
                             f"{', '.join(ARMS)}")
        if not 1 <= self.threads <= 64:
            raise UsageError(f"threads = {self.threads!r}: must be in [1, 64]")
        check_range("max_search_steps", self.max_search_steps, 1, 100, integer=True)
        check_range("max_tokens", self.max_tokens, 1, 10**7, integer=True)
        check_range("temperature", self.temperature, 0.0, 2.0)
        agent_factory(self.agent)  # an unknown agent fails here, named, before any work

    def search(self) -> SearchConfig:
        # The search runs in the agent's process, one query at a time: no fan-out.
        return SearchConfig(max_steps=self.max_search_steps, max_tokens=self.max_tokens, temperature=self.temperature,
                            seed=self.episodes.seed, concurrency=1)


@dataclass
class TaskCase:
    """One scene of the study: its ground truth and the graphs and maps it offers.

    Attributes
    ----------
    key : str
        ``"seed3"``.
    scene : Scene
        With its meshes (the world is built from them).
    doc : dict
        Its scene.json document.
    graphs : dict
        ``"gt"`` and, where built, ``"built"`` -> (graph, resolver of its nodes to ground-truth ids).
    maps : dict
        ``"built"`` -> the pipeline's map, where there is one (the oracle map is made from the world).
    """

    key: str
    scene: Scene
    doc: dict
    graphs: dict[str, tuple[SceneGraph, Resolver]]
    maps: dict[str, AgentMap] = field(default_factory=dict)


class Tally:
    """An LLM port that counts the calls and tokens that pass through it (reset per episode)."""

    def __init__(self, inner: LLM) -> None:
        self.inner = inner
        self.reset()

    @property
    def name(self) -> str:
        return self.inner.name

    def reset(self) -> None:
        self.calls = self.prompt_tokens = self.completion_tokens = 0

    def chat(self, request: ChatRequest) -> ChatResponse:
        self.calls += 1  # a call that fails counts too
        reply = self.inner.chat(request)
        self.prompt_tokens += reply.usage.prompt_tokens
        self.completion_tokens += reply.usage.completion_tokens
        return reply


def oracle_replies(case: TaskCase, graph: str, episodes: EpisodeSet) -> dict[str, dict]:
    """The right reply to every episode's goal, in the node ids of the case's graph `graph`: the
    nodes standing for its targets (none where the graph has none), or for a route the rooms of a
    shortest one through doors and stairs."""
    _, res = case.graphs[graph]
    nodes_of: dict[str, list[str]] = {}
    for node, gt in sorted([*res.objects.items(), *((n, r) for n, r in res.rooms.items() if r is not None)]):
        nodes_of.setdefault(gt, []).append(node)
    adjacency = room_adjacency(case.doc)
    out = {}
    for e in episodes.episodes:
        if e.type == "plan":
            start = _plan_start(case, e)
            route = shortest_path(adjacency, start, e.rooms[0]) or [start, e.rooms[0]]
            out[e.text] = {"path": [nodes_of[r][0] for r in route if nodes_of.get(r)] or ["R0"]}
        else:
            out[e.text] = {"nodes": [n for t in (e.rooms or e.objects) for n in nodes_of.get(t, [])]}
    return out


def _plan_start(case: TaskCase, episode) -> str:
    """The room a route episode starts in."""
    from shapely.geometry import Point, Polygon

    k, x, y, _ = episode.start
    floor = {f.index: f.id for f in case.scene.floors}[k]
    return next(r.id for r in case.scene.rooms if r.floor == floor and Polygon(r.polygon).covers(Point(x, y)))


@dataclass
class TaskStudyResult:
    """Every executed episode's row, the episode sets, and the true trajectories (for the report)."""

    config: TaskStudyConfig
    cases: list[TaskCase]
    episode_sets: list[EpisodeSet]
    rows: list[dict]
    trajectories: dict[tuple[str, str], list[tuple[int, float, float]]]
    llm: dict = field(default_factory=dict)


def run_task_study(cases: Sequence[TaskCase], llms: dict[str, Callable[[TaskCase, str, EpisodeSet], LLM]],
                   config: TaskStudyConfig = TaskStudyConfig(), *,
                   log: Callable[[str], None] | None = None) -> TaskStudyResult:
    """Make every case's episodes and run them in every arm with every LLM of `llms` (name ->
    ``(case, graph name, episodes) -> LLM``); see the module docstring. `log` hears of each scene done."""
    if not cases:
        raise UsageError("no scenes to run tasks in")

    def one(case: TaskCase):
        out = _run_case(case, llms, config)
        if log:
            log(f"tasks: {case.key}: {len(out[0].episodes)} episodes, {len(out[1])} runs")
        return out

    if config.threads > 1:
        with ThreadPoolExecutor(config.threads, thread_name_prefix="tasks") as pool:
            done = list(pool.map(one, cases))
    else:
        done = [one(c) for c in cases]
    rows = [r for _, case_rows, _ in done for r in case_rows]
    trajectories = {k: v for _, _, tr in done for k, v in tr.items()}
    return TaskStudyResult(config, list(cases), [s for s, _, _ in done], rows, trajectories)


def _run_case(case: TaskCase, llms, config: TaskStudyConfig):
    """(episode set, rows, trajectories) of one scene in every arm."""
    ec, robot = config.episodes, RobotConfig()
    factory = agent_factory(config.agent)
    env = ApartmentNavEnv(case.scene, camera=ec.camera, size=ec.size, robot=robot, max_steps=ec.max_steps,
                          observations=tuple(factory.observations), noise=config.noise)
    try:
        world = env.world
        geodesic, rays = Geodesic(world, robot), InstanceRays(case.scene)
        episodes = make_episodes(case.scene, case.doc, world, ec, key=case.key, robot=robot, geodesic=geodesic,
                                 rays=rays)
        intr = camera_preset(ec.camera, ec.size)
        truth = TaskTruth(case.scene, Visibility(case.scene, rays, intr, robot, ec.min_pixels), geodesic,
                          ec.success_distance)
        maps = {"oracle": oracle_map(world, robot), **case.maps}
        rows, trajectories = [], {}
        for arm in config.arms:
            graph_name, map_name = ARMS[arm]
            if graph_name not in case.graphs or map_name not in maps:
                continue
            graph, resolver = case.graphs[graph_name]
            for llm_name, make in llms.items():
                tally = Tally(make(case, graph_name, episodes))
                setup = AgentSetup(graph, maps[map_name], tally, robot, env.intrinsics, config.search(), world.margin)
                agent = make_agent(config.agent, setup)
                name = f"{arm}/{llm_name}"
                for e in episodes.episodes:
                    outcome = run_episode(env, agent, e, tally, ec)
                    rows.append({"arm": name, **score_episode(e, outcome, truth, graph, resolver)})
                    trajectories[(name, e.id)] = outcome.trajectory
        return episodes, rows, trajectories
    finally:
        env.close()


def run_episode(env: ApartmentNavEnv, agent, episode, tally: Tally, config: EpisodeConfig) -> Outcome:
    """Run `agent` through `episode` in `env` and record what it did (the harness reads the true state)."""
    k, x, y, yaw = episode.start
    obs, info = env.reset(options={"pose": (x, y, yaw), "floor": k, "goal": episode.text,
                                   "noise_seed": zlib.crc32(episode.id.encode())})
    tally.reset()
    agent.reset(Task(episode.text, episode.form, config.success_distance, config.max_steps))
    trajectory = [(k, x, y)]
    length, collisions, steps, stopped = 0.0, 0, 0, False
    while True:
        action = agent.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        k1, x1, y1, _ = env.state
        if k1 == trajectory[-1][0]:
            length += float(np.hypot(x1 - trajectory[-1][1], y1 - trajectory[-1][2]))
        trajectory.append((k1, x1, y1))
        collisions += int(info["collided"])
        if terminated or truncated:
            stopped = bool(terminated and action == STOP)
            break
    return Outcome(stopped, steps, collisions, length, env.state, agent.report(), tally.calls, tally.prompt_tokens,
                   tally.completion_tokens, trajectory)


def search_llms(name: str | None, options=None, cache=None, *, oracle: bool = True) -> tuple[dict, Callable[[], dict]]:
    """The LLMs of a study's arms (name -> ``(case, graph name, episodes) -> LLM``) and a function
    giving the chosen backend's call counts: `name` through `simharness.evaluation.queries.study.SearchBackend`
    (``prior`` the simulated search model; None: the prior), and, with `oracle`, the search oracle
    answering each episode from its graph's ground truth (`oracle_replies`)."""
    from simharness.evaluation.queries.study import SearchBackend
    from simharness.llm.backends import LLMOptions
    from simharness.llm.mocks.search_oracle import SearchOracleLLM

    def the_oracle(case: TaskCase, graph: str, episodes: EpisodeSet) -> LLM:
        return SearchOracleLLM(oracle_replies(case, graph, episodes))

    name = name or "prior"
    llms: dict[str, Callable] = {}
    stats: Callable[[], dict] = dict
    if name != "oracle":
        backend = SearchBackend(name, options or LLMOptions(), cache)
        llms[name] = lambda case, graph, episodes: backend._shared
        stats = lambda: {k: v for k, v in backend.stats(0).items() if k != "calls"}  # noqa: E731
    if oracle or name == "oracle":
        llms["oracle"] = the_oracle
    return llms, stats


def case_from_scene(key: str, scene: Scene, doc: dict, graph_dir=None) -> TaskCase:
    """A case with the ground-truth graph of `doc` and, given a built graph's folder (graph.json, and
    free_space.npz where the pipeline wrote one), the built graph and map."""
    from pathlib import Path

    from sg_pipeline.free_map import FILE_NAME
    from simharness.evaluation.gt_graph import gt_graph
    from simharness.evaluation.tasks.maps import built_map

    case = TaskCase(key, scene, doc, {"gt": (gt_graph(doc), Resolver.identity(doc))})
    if graph_dir is not None:
        graph = SceneGraph.read(Path(graph_dir) / "graph.json")
        case.graphs["built"] = (graph, Resolver.matched(scene, graph))
        if (Path(graph_dir) / FILE_NAME).exists():
            case.maps["built"] = built_map(graph_dir)
    return case


def case_from_graph_dir(graph_dir, scene_path=None) -> TaskCase:
    """The case of a built graph's folder: its scene from `scene_path` (scene.json or its folder), or
    from the dataset graph.json names (a dataset folder holds its scene.json and scene.glb)."""
    from pathlib import Path

    from scenes import read_scene
    from scenes.io import read_scene_doc

    graph_dir = Path(graph_dir)
    if not (graph_dir / "graph.json").exists():
        raise UsageError(f"--graph {graph_dir}: no graph.json there; give the folder a build wrote (graph/ of a run)")
    if scene_path is None:
        meta = SceneGraph.read(graph_dir / "graph.json").g.graph  # checked: a cut or damaged file is named
        if not meta.get("dataset"):
            raise UsageError(f"--graph {graph_dir}: graph.json names no dataset to find the scene in; give --scene")
        scene_path = (graph_dir / meta["dataset"]).resolve()
    scene_path = Path(scene_path)
    doc = read_scene_doc(scene_path)
    folder = scene_path if scene_path.is_dir() else scene_path.parent
    if not (folder / "scene.glb").exists():
        raise UsageError(f"--scene {scene_path}: no scene.glb beside its scene.json; the robot needs the meshes")
    return case_from_scene(f"seed{doc.get('seed')}", read_scene(folder), doc, graph_dir)
