"""Options generated from config dataclasses: types from the annotations, help from the docstrings,
nested configs as dotted options that reach the run they configure."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field

import pytest

from simharness import configs
from simharness.cli import build_parser, main
from simharness.cli.options import Naming, add_config_options, config_from
from simharness.run import RunConfig


@dataclass(frozen=True)
class Inner:
    """A nested config.

    Attributes
    ----------
    rate : float
        A share in [0, 1].
    """

    rate: float = 0.5


@dataclass(frozen=True)
class Sample:
    """Every kind of field a config has (annotations are strings here: ``from __future__ import annotations``).

    Attributes
    ----------
    count : int
        How many.
    scale : float
        How much, in metres.
    name : str
        Which.
    loud : bool
        Off unless given.
    keep : bool
        On unless --no-keep.
    band : (float, float)
        Low and high, in metres.
    labels : tuple of str
        Names.
    limit : int or None
        Unset by default.
    inner : Inner
        The nested config.
    """

    count: int = 3
    scale: float = 1.5
    name: str = "a"
    loud: bool = False
    keep: bool = True
    band: tuple[float, float] = (0.1, 1.4)
    labels: tuple[str, ...] = ("x", "y")
    limit: int | None = None
    inner: Inner = field(default_factory=Inner)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="t", exit_on_error=False)
    add_config_options(p, Sample, Sample(), Naming(prefixes={"": ""}, flags={"scale": "--scale-m"}))
    return p


def test_each_field_becomes_an_option_of_its_annotated_type():
    args = _parser().parse_args(["--count", "7", "--scale-m", "2", "--name", "b", "--loud", "--no-keep",
                                 "--band", "0.2,1.0", "--labels", "p,q,r", "--limit", "4", "--inner.rate", "0.25"])
    got = config_from(args, Sample())
    assert got == Sample(7, 2.0, "b", True, False, (0.2, 1.0), ("p", "q", "r"), 4, Inner(0.25))
    assert type(got.count) is int and type(got.scale) is float and type(got.limit) is int
    # Options not given leave the base as it is.
    assert config_from(_parser().parse_args([]), Sample(count=9)) == Sample(count=9)


def test_help_comes_from_the_field_docstrings_with_the_base_default():
    text = _parser().format_help()
    assert "--count N" in text and "How many. (default 3)" in text
    assert "--scale-m X" in text and "--inner.rate X" in text and "A share in [0, 1]. (default 0.5)" in text
    assert "--band LO,HI" in text and "(default 0.1,1.4)" in text and "--keep, --no-keep" in text
    assert "Unset by default. (default: unset)" in text


@pytest.mark.parametrize("argv, message", [
    (["--count", "2.5"], "argument --count: '2.5' is not a whole number"),
    (["--scale-m", "far"], "argument --scale-m: 'far' is not a number"),
    (["--band", "1"], "argument --band: '1' is not two numbers LO,HI"),
])
def test_a_bad_value_is_refused_naming_it(argv, message):
    with pytest.raises(argparse.ArgumentError, match=message):
        _parser().parse_args(argv)


def test_every_setting_of_a_run_has_one_option():
    run = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices["run"]
    dests = {a.dest for a in run._actions}
    paths = {p for p, _ in configs.leaves(RunConfig())} - set(RunConfig.DERIVED)
    assert {p for p in paths if "cfg:" + p not in dests} == {"build.objects"}  # None: its fields are options
    from sg_pipeline.objects import ObjectsConfig

    assert all(f"cfg:build.objects.{f}" in dests for f in ObjectsConfig.__dataclass_fields__)


def test_objects_options_start_from_the_preset_of_the_runs_segmenter():
    from dataclasses import replace

    from sg_pipeline.objects import OBJECTS_PRESETS
    from simharness.cli.common import run_config_from

    parser = build_parser()
    for noise, preset in (("none", "gt"), ("detector-good", "detector")):
        args = parser.parse_args(["run", "--out", "x", "--noise", noise, "--objects.min-observations", "1"])
        got = run_config_from(args, RunConfig()).build.objects
        assert got == replace(OBJECTS_PRESETS[preset], min_observations=1), noise
    args = parser.parse_args(["run", "--out", "x", "--noise", "detector-good"])
    assert run_config_from(args, RunConfig()).build.objects is None  # none given: the build picks the preset


@pytest.mark.parametrize("argv, message", [
    (["--objects.min-detection-rate", "abc"], "argument --objects.min-detection-rate: 'abc' is not a number"),
    (["--rooms-rule", "plato"], "argument --rooms-rule: invalid choice: 'plato'. Did you mean 'plateau'?"),
    (["--renderer", "elg"], "argument --renderer: invalid choice: 'elg'. Did you mean 'egl'?"),
])
def test_a_bad_run_option_exits_2_naming_the_value(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--out", str(tmp_path / "r"), *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.splitlines()) == 2  # a short usage, not the hundred lines of every option
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv, message", [
    (["--fps", "0"], "robot fps = 0.0: must be > 0"),
    (["--segmenter", "detecter"], "unknown segmenter 'detecter'. Did you mean 'detector'?"),
    (["--descriptor", "biltin"], "unknown descriptor 'biltin'. Did you mean 'builtin'?"),
    (["--noise", "realistc"], "unknown noise preset 'realistc'. Did you mean 'realistic'?"),
    (["--annotation.typical", "kitchen,atic"], "'atic'"),
])
def test_a_value_the_config_refuses_exits_2_naming_it_before_any_work(argv, message, tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "r"), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_nested_options_reach_the_build(tmp_path):
    from sg_pipeline.objects import OBJECTS_PRESETS

    out = tmp_path / "run"
    assert main(["run", "--seed", "2", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none",
                 "--quiet", "--out", str(out), "--objects.min-observations", "1", "--mesh.voxel-size", "0.1",
                 "--rooms.min-area", "0.75", "--poses", "given"]) == 0
    built = json.loads((out / "graph" / "graph.json").read_text())["graph"]["config"]
    # The one field given, on the objects preset of the run's segmenter (gt: no noise): its other fields kept.
    gt = {k: (list(v) if isinstance(v, tuple) else v) for k, v in OBJECTS_PRESETS["gt"].__dict__.items()}
    assert built["objects"] == {**gt, "min_observations": 1}
    assert (built["mesh"]["voxel_size"], built["rooms"]["min_area"], built["poses"]["mode"]) == (0.1, 0.75, "given")
    assert built["segmenter"] == "gt"
    recorded = json.loads((out / "run.json").read_text())["config"]
    assert recorded["build"]["objects"]["min_observations"] == 1 and recorded["build"]["segmenter"] == "auto"
    assert recorded["render"]["robot"]["fps"] == 0.5 and recorded["render"]["seed"] == 2
    # A resumed run with another nested value redoes the build, not the render.
    assert main(["run", "--seed", "2", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none",
                 "--quiet", "--out", str(out), "--objects.min-observations", "2", "--mesh.voxel-size", "0.1",
                 "--rooms.min-area", "0.75", "--poses", "given", "--resume"]) == 0
    stages = json.loads((out / "run.json").read_text())["stages"]
    assert json.loads((out / "graph" / "graph.json").read_text())["graph"]["config"]["objects"]["min_observations"] == 2
    assert set(stages) == {"generate", "render", "build", "score", "report"}
