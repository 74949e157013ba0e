"""`RunConfig`: every setting of a run, composed of the render's, the pipeline's and the LLM's, with
the checks that refuse a setting no stage could use before any work."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from typing import ClassVar

from scenes.spec import ApartmentSpec
from sensors.camera import Intrinsics
from sensors.threads import MAX_THREADS, default_threads
from sg_pipeline.build import BuildConfig
from simharness.errors import ConfigError, UsageError, check_range, did_you_mean, unknown_name_error
from simharness.evaluation.exploration.loop import EXPLORE_PREFIX, ExploreConfig, check_frames
from simharness.llm.backends import LLMOptions
from simharness.scene_source import SceneSource
from simharness.sim.render_dataset import RenderConfig
from simharness.sim.robot import RobotConfig

#: The schema of run.json, whose ``config`` a RunConfig reads back (`RunConfig.from_dict`).
RUN_SCHEMA = "simharness.run/1"
#: LLM names that need no `LLMOptions`: none, and the oracle, which the harness builds from the truth.
_NO_OPTIONS = (None, "oracle")
#: The build segmenter of a run that names none: the detector where the noise simulates detections,
#: else the `gt` oracle (`RunConfig.pipeline`).
AUTO_SEGMENTER = "auto"


def _run_render() -> RenderConfig:
    # A run tours at 1 frame/s (the robot's own default, 5, is for datasets of other pipelines).
    return RenderConfig(robot=RobotConfig(fps=1.0))


def _run_build() -> BuildConfig:
    return BuildConfig(segmenter=AUTO_SEGMENTER)


@dataclass(frozen=True)
class RunConfig:
    """One run of the loop, made of the configs its stages are handed.

    Attributes
    ----------
    seed : int
        Seed of the apartment, the tours, the noise and the LLM mocks.
    scene : SceneSource
        The apartment: a spec to generate (its seed is always the run's), or a scene folder.
    camera : str
        Camera preset (intrinsics scaled to `size`).
    size : (int, int)
        Image width and height in pixels.
    render : RenderConfig
        Renderer, noise (a preset or a noise spec, `sensors.noise.noise_preset`: depth, colour and
        odometry noise feed the pipeline its noisy variants, a detector preset makes it segment
        with the simulated detections) and robot; its seed is always the run's.
    build : BuildConfig
        The pipeline's settings; a segmenter of ``auto`` (the default) is ``detector`` where the
        noise simulates detections, else the ``gt`` oracle; ``noisy`` always follows the noise.
    llm : str or None
        LLM backend for object attributes, room labels and floor descriptions: oracle, prior,
        replay:PATH, openai:MODEL or an endpoint URL; None runs without an LLM.
    llm_options : LLMOptions
        Settings of the `llm` backend (mock rates, endpoint, model, key variable, timeouts, retries).
    max_llm_failures : float
        The quality gate on the LLM: a run whose share of LLM calls that failed after retries is
        above this, in [0, 1], exits 1 (its outputs are still written).
    queries : bool
        Also run the query study (`simharness.evaluation.queries`) on the built graph beside the ground-truth
        graph, searched by the `llm` backend's search model: metrics.json ``queries``, a section of
        report.md.
    tasks : bool
        Also run the task study (`simharness.evaluation.tasks`): the queries executed by the robot in
        every arm (ground-truth and built graph, ground-truth and built map, the `llm` backend's search
        model and the search oracle): metrics.json ``tasks`` (success, SPL), a section of report.md.
    frames : str
        How the frames are made: ``tour`` (the render's tours, planned on the ground-truth map) or
        ``explore:POLICY`` (a policy explores on the pipeline's own map as it is built:
        frontier, frontier-places, random, tour (the ground-truth tours replayed, an oracle) or
        MODULE:CLASS); an exploration also writes curves.json and exploration.json.
    explore : ExploreConfig
        The exploration's budget, sampling and reference (with ``frames`` explore:POLICY).
    threads : int
        Threads of each part that runs several (the render's bake and PNG writers, the objects layer,
        scoring), in [1, 64]; no output depends on it, so a run resumes with any (run.json leaves it
        out). SIMHARNESS_THREADS sets the default where it holds such a number (else 2).
    """

    seed: int = 1
    scene: SceneSource = field(default_factory=SceneSource)
    camera: str = "femto-bolt"
    size: tuple[int, int] = (320, 240)
    render: RenderConfig = field(default_factory=_run_render)
    build: BuildConfig = field(default_factory=_run_build)
    llm: str | None = "prior"
    llm_options: LLMOptions = field(default_factory=LLMOptions)
    max_llm_failures: float = 0.1
    queries: bool = False
    tasks: bool = False
    frames: str = "tour"
    explore: ExploreConfig = field(default_factory=ExploreConfig)
    threads: int = field(default_factory=default_threads)

    #: Paths set from other fields, never on their own: the spec's and the render's seed are the run's,
    #: and the build reads the noisy variants exactly when the noise writes them.
    DERIVED: ClassVar[tuple[str, ...]] = ("scene.spec.seed", "render.seed", "build.noisy")

    def __post_init__(self) -> None:
        _check_run(self)
        object.__setattr__(self, "size", tuple(self.size))
        noisy = self.render.noise_model.noisy  # a bad preset or spec item fails here, named, before any work
        object.__setattr__(self, "scene", self.scene.seeded(self.seed))
        object.__setattr__(self, "render", replace(self.render, seed=self.seed))
        object.__setattr__(self, "build", replace(self.build, noisy=noisy))

    def recorded(self) -> dict:
        """The run's settings as plain data, as run.json's ``config`` holds them: every field but
        `threads` (the machine's share of cores, which no output depends on)."""
        doc = asdict(self)
        doc.pop("threads")
        return json.loads(json.dumps(doc))

    def spec(self) -> ApartmentSpec:
        """The generate stage's apartment spec (unused where `scene` names a folder)."""
        return self.scene.spec

    @classmethod
    def from_dict(cls, doc: dict, where: str, base: RunConfig | None = None) -> RunConfig:
        """`base` (the defaults where None) with the settings of a config file: run.json (its ``config``) or
        a table of `RunConfig`'s fields. ``preset`` names the spec to start from (an older run.json
        records its apartment so), before the file's ``scene.spec`` fields."""
        from scenes.spec import PRESETS
        from simharness.configs import merge

        doc = dict(doc.get("config", {}) if doc.get("schema") == RUN_SCHEMA else doc)
        config = base or cls()
        if "preset" in doc:
            name = doc.pop("preset")
            if name not in PRESETS:
                raise ConfigError(f"{where}: preset = {name!r}: unknown.{did_you_mean(str(name), PRESETS)} "
                                  f"Known: {', '.join(PRESETS)}")
            config = replace(config, scene=replace(config.scene, spec=PRESETS[name]))
        # Objects settings start from the preset of the segmenter the rest of the file gives (as the CLI's).
        objects = None
        if isinstance(doc.get("build"), dict) and isinstance(doc["build"].get("objects"), dict):
            doc["build"] = dict(doc["build"])
            objects = doc["build"].pop("objects")
        config = merge(config, doc, where)
        if objects is None:
            return config
        segmenter = config.pipeline().segmenter
        return merge(config, {"build": {"objects": objects}}, where, fill=lambda parent, name: objects_preset(segmenter))

    def intrinsics(self) -> Intrinsics:
        """The render stage's camera."""
        from sensors.camera import camera

        return camera(self.camera, self.size)

    @property
    def policy(self) -> str | None:
        """The exploration policy of ``frames`` explore:POLICY; None for the render's tours."""
        return self.frames.split(":", 1)[1] if self.frames.startswith(EXPLORE_PREFIX) else None

    def pipeline(self) -> BuildConfig:
        """The build stage's config: `build` with an ``auto`` segmenter chosen by the noise."""
        if self.build.segmenter != AUTO_SEGMENTER:
            return self.build
        detector = self.render.noise_model.detector is not None
        return replace(self.build, segmenter="detector" if detector else "gt")


def objects_preset(segmenter: str):
    """The objects config a build with `segmenter` uses when it names none (`sg_pipeline.build.Pipeline`)."""
    from sg_pipeline.objects import OBJECTS_PRESETS

    return OBJECTS_PRESETS["gt" if segmenter == "gt" else "detector"]


def _check_run(c: RunConfig) -> None:
    """`UsageError` naming the first setting of `c` that no stage could use."""
    from sensors.camera import PRESETS as CAMERAS
    from sensors.render.registry import RENDERER_NAMES
    from sg_pipeline.descriptors.registry import DESCRIPTOR_NAMES, DESCRIPTORS
    from sg_pipeline.segmentation.registry import segmenter_entry

    if isinstance(c.seed, bool) or not isinstance(c.seed, int) or c.seed < 0:
        raise UsageError(f"seed = {c.seed!r}: must be an integer >= 0")
    for name, value, want in (("scene", c.scene, SceneSource), ("render", c.render, RenderConfig),
                              ("build", c.build, BuildConfig), ("llm_options", c.llm_options, LLMOptions)):
        if not isinstance(value, want):
            raise UsageError(f"{name} = {value!r}: must be a {want.__name__}")
    if c.camera not in CAMERAS:
        raise UsageError(f"camera = {c.camera!r}: valid are {', '.join(sorted(CAMERAS))}")
    if c.render.renderer not in RENDERER_NAMES:
        raise unknown_name_error("renderer", c.render.renderer, RENDERER_NAMES)
    # Names only, checked before any work: a descriptor's model is loaded by the build.
    if c.build.descriptor.split(":", 1)[0] not in DESCRIPTORS:
        raise unknown_name_error("descriptor", c.build.descriptor, DESCRIPTOR_NAMES)
    size = tuple(c.size) if isinstance(c.size, (tuple, list)) else ()
    if len(size) != 2 or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size):
        raise UsageError(f"size = {c.size!r}: must be (width, height), two whole numbers of pixels > 0")
    if c.build.segmenter != AUTO_SEGMENTER:
        segmenter_entry(c.build.segmenter)  # an unknown name fails here, with the nearest known one
    share = c.max_llm_failures
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
        raise UsageError(f"max_llm_failures = {share!r}: must be a share in [0, 1]")
    check_range("threads", c.threads, 1, MAX_THREADS, integer=True)
    if not isinstance(c.explore, ExploreConfig):
        raise UsageError(f"explore = {c.explore!r}: must be an ExploreConfig")
    check_frames(c.frames)
