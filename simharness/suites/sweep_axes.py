"""The conditions a sweep varies: one `AxisKind` per axis name, in the registry `AXES`.

An axis turns one of its values into changes of a base `RunConfig`: fields of the composed config
by their dotted paths (image size, frame rate, pose mode) or items of a noise spec
(`sensors.noise.noise_preset`) applied on top of the base's noise preset, so every other setting
of the base stays as it is. Values are numbers or names; each
axis checks its own and says what it takes.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from sensors.detector import DETECTOR_PRESETS
from sg_pipeline.poses import POSE_MODES
from simharness.errors import UsageError, did_you_mean

#: A value of an axis: a number (noise levels, rates, frame rates) or a name (presets, image sizes).
Value = float | str


@dataclass(frozen=True)
class Change:
    """What one axis value does to the base run.

    Attributes
    ----------
    run : tuple of (str, object)
        `RunConfig` fields to replace, (dotted path, value): size, render.robot.fps, build.poses.mode.
    noise : tuple of str
        Noise spec items (``CHANNEL.FIELD=VALUE`` or ``CHANNEL=NAME``) added after the base's.
    """

    run: tuple[tuple[str, object], ...] = ()
    noise: tuple[str, ...] = ()


@dataclass(frozen=True)
class AxisKind:
    """One kind of condition a sweep can vary.

    Attributes
    ----------
    name : str
        The axis name of ``--vary NAME=V1,V2,...``.
    takes : str
        What a value is, with its unit, for help and error messages.
    parse : callable
        Text of one value -> the value; raises ValueError with the reason.
    change : callable
        (value, base_has_depth) -> `Change`; `base_has_depth` says whether the base noise has a
        depth model (an axis of depth noise starts from it, or from a plain Gaussian model).
    """

    name: str
    takes: str
    parse: Callable[[str], Value]
    change: Callable[[Value, bool], Change]


def _number(lo: float, hi: float, *, lo_open: bool = False) -> Callable[[str], float]:
    def parse(text: str) -> float:
        v = float(text)
        if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
            raise ValueError(f"must be a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]")
        return v

    return parse


def _name_of(names) -> Callable[[str], str]:
    def parse(text: str) -> str:
        if text not in names:
            raise ValueError(f"is unknown.{did_you_mean(text, names)}")
        return text

    return parse


def _size(text: str) -> str:
    m = re.fullmatch(r"(\d+)x(\d+)", text)
    if not m or int(m.group(1)) == 0 or int(m.group(2)) == 0:
        raise ValueError("is not WIDTHxHEIGHT in whole pixels > 0 (e.g. 160x120)")
    return f"{int(m.group(1))}x{int(m.group(2))}"


def _depth_sigma(v: Value, base_has_depth: bool) -> Change:
    # sigma_per_m = v / 2 keeps the femto-bolt preset's ratio (2 mm + 1 mm per metre is depth_sigma 0.002).
    items = ("depth.kind=tof", f"depth.sigma_m={v!r}", f"depth.sigma_per_m={v / 2!r}")
    return Change(noise=items if base_has_depth else (*items, "depth.edge_px=0"))


def _drift(v: Value, base_has_depth: bool) -> Change:
    # The drift preset's proportions: 2 cm/m translation, 0.02 rad/rad and 0.005 rad/m heading.
    return Change(noise=(f"odometry.sigma_translation={v!r}", f"odometry.sigma_yaw={v!r}",
                         f"odometry.sigma_yaw_per_m={v / 4!r}"))


def _size_change(v: Value, base_has_depth: bool) -> Change:
    w, h = str(v).split("x")
    return Change(run=(("size", (int(w), int(h))),))


def _frames(text: str) -> str:
    from simharness.evaluation.exploration.loop import check_frames

    try:
        check_frames(text)
    except UsageError as e:
        raise ValueError(f"is no frames setting ({e})") from None
    return text


_KINDS = (
    AxisKind("depth_sigma", "a depth noise level in metres (time of flight: sigma_z = v + v/2 per metre of depth, "
             "on the base noise's depth model, or a plain Gaussian one where it has none; femto-bolt is 0.002)",
             _number(0.0, 1.0), _depth_sigma),
    AxisKind("drift", "odometry drift in metres per metre travelled (sigma_translation = sigma_yaw = v, "
             "sigma_yaw_per_m = v/4; the drift preset is 0.02)", _number(0.0, 1.0), _drift),
    AxisKind("miss_rate", "the detector's miss rate, a share in [0, 1] (on the base noise's detector, or a "
             "perfect one)", _number(0.0, 1.0), lambda v, _: Change(noise=(f"detector.miss_rate={v!r}",))),
    AxisKind("confusion_rate", "the detector's class confusion rate, a share in [0, 1] (as miss_rate)",
             _number(0.0, 1.0), lambda v, _: Change(noise=(f"detector.confusion_rate={v!r}",))),
    AxisKind("detector", f"a detector preset: {', '.join(DETECTOR_PRESETS)}", _name_of(list(DETECTOR_PRESETS)),
             lambda v, _: Change(noise=(f"detector={v}",))),
    AxisKind("size", "the image size WIDTHxHEIGHT in pixels (e.g. 160x120)", _size, _size_change),
    AxisKind("fps", "frames per second along the tours, > 0", _number(0.0, math.inf, lo_open=True),
             lambda v, _: Change(run=(("render.robot.fps", v),))),
    AxisKind("frames", "how the frames are made: tour (the render's ground-truth tours) or explore:POLICY (a policy "
             "exploring on the pipeline's own map: frontier, frontier-places, random, tour, MODULE:CLASS)",
             _frames, lambda v, _: Change(run=(("frames", v),))),
    AxisKind("poses", f"how the build takes its poses: {', '.join(POSE_MODES)} (pose correction off, on, or on "
             "for noisy runs)", _name_of(list(POSE_MODES)), lambda v, _: Change(run=(("build.poses.mode", v),))),
)

#: Every axis a sweep can vary, by name.
AXES: dict[str, AxisKind] = {k.name: k for k in _KINDS}


def axis_kind(name: str) -> AxisKind:
    """The axis called `name`; `UsageError` naming it, the nearest name and every valid one otherwise."""
    if name not in AXES:
        raise UsageError(f"unknown sweep axis {name!r}.{did_you_mean(name, AXES)} Valid axes: {', '.join(AXES)}")
    return AXES[name]


def parse_value(name: str, text: str) -> Value:
    """One value of axis `name` from text; `UsageError` naming the value and what the axis takes."""
    kind = axis_kind(name)
    try:
        return kind.parse(text.strip())
    except ValueError as e:
        reason = str(e) if not str(e).startswith("could not convert") else "is not a number"
        sep = "" if reason.endswith("?") else ";"
        raise UsageError(f"sweep axis {name}: value {text.strip()!r} {reason}{sep} {name} takes {kind.takes}") from None


def label(value: Value) -> str:
    """A value as it appears in cell names and tables (``0.005``, ``160x120``, ``poor``)."""
    return f"{value:g}" if isinstance(value, float) else str(value)
