"""Sensor noise models: depth (structured light, time of flight), rgb, wheel odometry; and their presets.

Each model is a frozen, documented config with ``apply(..., rng)``; every random number comes from
the `numpy.random.Generator` passed in, so the same seed gives the same bytes. Noise is off unless
asked: the default preset, "none", has no model at all. A `NoiseConfig` bundles one optional model
per channel (the detector's lives in `sensors.detector`).

Depth cameras err in two ways (`DEPTH_MODELS`, by `DepthNoise.kind`): each kind is one class of the
`DepthModel` protocol; `DepthNoise` holds the settings of every kind (so that a noise spec can switch
``depth.kind`` and set fields in any order) and the edge and speckle effects they share.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from scipy import ndimage

from sensors.camera import Intrinsics
from sensors.detector import DETECTOR_PRESETS, DetectorConfig, check_range, preset_lookup
from sensors.errors import NoiseError
from sensors.errors import did_you_mean


@runtime_checkable
class DepthModel(Protocol):
    """How one kind of depth camera measures: noisy depth from true depth and one normal draw per pixel."""

    def measure(self, z: np.ndarray, valid: np.ndarray, gauss: np.ndarray,
                intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """The depth the camera reports, before range limits, edge effects and speckle.

        Parameters
        ----------
        z : (H, W) float64
            True depth, metres along the camera z axis; 0 where not `valid`.
        valid : (H, W) bool
            Pixels inside the camera's depth range.
        gauss : (H, W) float64
            Standard normal draws, one per pixel (drawn by the caller in a fixed order).
        intrinsics : Intrinsics

        Returns
        -------
        noisy : (H, W) float64
            Measured depth, metres (any value where not valid).
        valid : (H, W) bool
            Pixels that still measure something (`valid` less any the model loses).
        """
        ...


@dataclass(frozen=True)
class StructuredLight:
    """RealSense-like active stereo: noise in disparity, so the depth error grows with z^2.

    Attributes
    ----------
    baseline_m : float
        Stereo baseline in metres.
    sigma_disparity_px : float
        Disparity noise in pixels: sigma_z = z^2 * sigma_disparity_px / (fx * baseline_m).
    subpixel_px : float
        Disparity quantisation step in pixels; 0 turns it off.
    """

    baseline_m: float = 0.05
    sigma_disparity_px: float = 0.08
    subpixel_px: float = 1 / 32

    def measure(self, z: np.ndarray, valid: np.ndarray, gauss: np.ndarray,
                intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        scale = intrinsics.fx * self.baseline_m  # disparity (px) = scale / z
        disparity = scale / np.where(valid, z, 1.0) + self.sigma_disparity_px * gauss
        if self.subpixel_px > 0:
            disparity = np.round(disparity / self.subpixel_px) * self.subpixel_px
        valid = valid & (disparity > 0)
        return scale / np.where(valid, disparity, 1.0), valid


@dataclass(frozen=True)
class TimeOfFlight:
    """Femto Bolt / Azure Kinect-like time of flight: roughly constant error.

    Attributes
    ----------
    sigma_m : float
        Constant depth noise in metres.
    sigma_per_m : float
        Depth noise growth in metres per metre of depth: sigma_z = sigma_m + sigma_per_m * z.
    """

    sigma_m: float = 0.002
    sigma_per_m: float = 0.001

    def measure(self, z: np.ndarray, valid: np.ndarray, gauss: np.ndarray,
                intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        return z + (self.sigma_m + self.sigma_per_m * z) * gauss, valid


#: Depth camera models by `DepthNoise.kind`; each takes its fields from the `DepthNoise`.
DEPTH_MODELS: dict[str, type[DepthModel]] = {"structured_light": StructuredLight, "tof": TimeOfFlight}
DEPTH_KINDS = tuple(DEPTH_MODELS)


@dataclass(frozen=True)
class DepthNoise:
    """Depth camera noise.

    Attributes
    ----------
    kind : str
        The camera's model, a name of `DEPTH_MODELS`: "structured_light" (`StructuredLight`) or
        "tof" (`TimeOfFlight`).
    baseline_m, sigma_disparity_px, subpixel_px : float
        `StructuredLight`'s fields (used when kind is "structured_light").
    sigma_m, sigma_per_m : float
        `TimeOfFlight`'s fields (used when kind is "tof").
    edge_jump_m : float
        A depth discontinuity is a step larger than this between 8-neighbouring valid pixels, metres.
    edge_px : int
        Pixels less than this far from a discontinuity are edge pixels (1: only the pixels on
        either side of it); 0 turns edge effects off.
    edge_dropout : float
        Probability that an edge pixel reads no depth (shadowing, mixed returns).
    flying_pixels : float
        Probability that a surviving edge pixel reads a depth between the near and far side
        (tof mixed-pixel returns).
    dropout_rate : float
        Probability that any valid pixel reads no depth (speckle).
    """

    kind: str = "structured_light"
    baseline_m: float = 0.05
    sigma_disparity_px: float = 0.08
    subpixel_px: float = 1 / 32
    sigma_m: float = 0.002
    sigma_per_m: float = 0.001
    edge_jump_m: float = 0.1
    edge_px: int = 1
    edge_dropout: float = 0.5
    flying_pixels: float = 0.0
    dropout_rate: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in DEPTH_MODELS:
            raise NoiseError(f"DepthNoise kind = {self.kind!r}: must be one of {', '.join(DEPTH_MODELS)}."
                             f"{did_you_mean(self.kind, DEPTH_MODELS)}")
        if not isinstance(self.edge_px, (int, np.integer)) or self.edge_px < 0:
            raise NoiseError(f"DepthNoise edge_px = {self.edge_px!r}: must be an integer >= 0")
        for name in ("edge_dropout", "flying_pixels", "dropout_rate"):
            check_range(self, name, 0.0, 1.0)
        for name in ("sigma_disparity_px", "subpixel_px", "sigma_m", "sigma_per_m"):
            check_range(self, name, 0.0, math.inf)
        for name in ("baseline_m", "edge_jump_m"):
            check_range(self, name, 1e-9, math.inf)

    @property
    def model(self) -> DepthModel:
        """The `DEPTH_MODELS` entry of `kind`, made from this config's fields of that model."""
        cls = DEPTH_MODELS[self.kind]
        return cls(**{f.name: getattr(self, f.name) for f in dataclasses.fields(cls)})

    def apply(self, depth: np.ndarray, intrinsics: Intrinsics, rng: np.random.Generator) -> np.ndarray:
        """Noisy depth.

        Parameters
        ----------
        depth : (H, W) float32
            True depth, metres along the camera z axis; 0 where invalid.
        intrinsics : Intrinsics
            The camera: its size must match `depth`; `fx` sets the disparity scale; the sensor
            reports 0 outside [depth_min, depth_max].
        rng : numpy.random.Generator

        Returns
        -------
        (H, W) float32
            Metres; 0 where invalid (every pixel invalid in `depth` stays 0). Every other value is
            within [depth_min, depth_max].
        """
        depth = np.asarray(depth)
        if depth.shape != (intrinsics.height, intrinsics.width) or depth.dtype.kind != "f":
            raise NoiseError(f"DepthNoise.apply: depth is {depth.dtype} {depth.shape}; expected (H, W) float "
                             f"of the intrinsics' size ({intrinsics.height}, {intrinsics.width})")
        z = np.where(np.isfinite(depth), depth, 0.0).astype(np.float64)
        valid = (z >= intrinsics.depth_min) & (z <= intrinsics.depth_max)
        z = np.where(valid, z, 0.0)
        # Draw full-size fields in a fixed order so that the draws never depend on the content.
        u_edge, u_fly, u_mix, u_drop = (rng.random(z.shape) for _ in range(4))
        gauss = rng.standard_normal(z.shape)

        edges = self._edge_pixels(z, valid)
        if self.flying_pixels > 0 and edges.any():
            size = 2 * self.edge_px + 1
            near = ndimage.minimum_filter(np.where(valid, z, np.inf), size=size)
            far = ndimage.maximum_filter(z, size=size)
            near = np.where(np.isfinite(near), near, far)  # no valid neighbour: nothing to fly between
            flying = edges & (u_fly < self.flying_pixels)
            z = np.where(flying, near + u_mix * (far - near), z)
        drop = (edges & (u_edge < self.edge_dropout)) | (u_drop < self.dropout_rate)

        noisy, valid = self.model.measure(z, valid, gauss, intrinsics)
        keep = valid & ~drop & (noisy >= intrinsics.depth_min) & (noisy <= intrinsics.depth_max)
        return np.where(keep, noisy, 0.0).astype(np.float32)

    def _edge_pixels(self, z: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """(H, W) bool: pixels less than `edge_px` from a step > `edge_jump_m` between valid 8-neighbours."""
        jump = np.zeros(z.shape, bool)
        if self.edge_px == 0:
            return jump
        h, w = z.shape
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            # The pair (a, b) is a pixel and its neighbour at (dy, dx); both sides of a step are marked.
            a = (slice(0, h - dy), slice(max(-dx, 0), w - max(dx, 0)))
            b = (slice(dy, h), slice(max(dx, 0), w - max(-dx, 0)))
            step = valid[a] & valid[b] & (np.abs(z[a] - z[b]) > self.edge_jump_m)
            jump[a] |= step
            jump[b] |= step
        if self.edge_px > 1:
            jump = ndimage.binary_dilation(jump, np.ones((3, 3), bool), iterations=self.edge_px - 1)
        return jump & valid


@dataclass(frozen=True)
class RgbNoise:
    """Colour camera noise.

    Attributes
    ----------
    read_sigma : float
        Gaussian read noise, standard deviation in 0-255 units.
    shot_gain : float
        Shot noise: each channel value I becomes gain * Poisson(I / gain), so its variance is
        gain * I (0-255 units); 0 turns it off.
    """

    read_sigma: float = 2.0
    shot_gain: float = 0.5

    def __post_init__(self) -> None:
        for name in ("read_sigma", "shot_gain"):
            check_range(self, name, 0.0, math.inf)

    def apply(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Noisy colours: (H, W, 3) uint8 in, (H, W, 3) uint8 out (rounded, clipped to 0..255)."""
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise NoiseError(f"RgbNoise.apply: rgb is {rgb.dtype} {rgb.shape}; expected (H, W, 3) uint8")
        value = rgb.astype(np.float64)
        if self.shot_gain > 0:
            value = self.shot_gain * rng.poisson(value / self.shot_gain)
        value += self.read_sigma * rng.standard_normal(rgb.shape)
        return np.clip(np.rint(value), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class OdometryDrift:
    """Wheel odometry drift of a planar robot.

    Each true relative motion between consecutive poses (a translation of d metres in the robot's
    heading frame and a turn of dyaw radians about the world z axis) is measured with independent
    noise: the translation gets an error of standard deviation ``sigma_translation * d`` per
    horizontal axis, the turn an error of ``sigma_yaw * |dyaw| + sigma_yaw_per_m * d``. The measured
    motions are integrated, so the error accumulates. Only x, y and yaw drift; height, roll and
    pitch stay as in the true pose.

    Attributes
    ----------
    sigma_translation : float
        Translation error in metres per metre travelled (per step, per horizontal axis).
    sigma_yaw : float
        Heading error in radians per radian turned.
    sigma_yaw_per_m : float
        Heading error in radians per metre travelled.
    """

    sigma_translation: float = 0.02
    sigma_yaw: float = 0.02
    sigma_yaw_per_m: float = 0.005

    def __post_init__(self) -> None:
        for name in ("sigma_translation", "sigma_yaw", "sigma_yaw_per_m"):
            check_range(self, name, 0.0, math.inf)

    def apply(self, poses: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Drifted poses.

        Parameters
        ----------
        poses : (N, 4, 4) float64
            True `T_world_camera`, OpenCV camera axes, world z up.
        rng : numpy.random.Generator

        Returns
        -------
        (N, 4, 4) float64
            The poses odometry would report; the first equals the true first pose exactly.
        """
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise NoiseError(f"OdometryDrift.apply: poses are {poses.shape}; expected (N, 4, 4)")
        n = len(poses)
        out = poses.copy()
        if n < 2:
            return out
        yaw = _headings(poses[:, :3, :3])
        xy = poses[:, :2, 3]
        gauss = rng.standard_normal((n - 1, 3))
        est_xy, est_yaw = xy[0].copy(), yaw[0]
        for i in range(1, n):
            est_xy, est_yaw = self._integrate(est_xy, est_yaw, xy[i - 1], yaw[i - 1], xy[i], yaw[i], gauss[i - 1])
            out[i] = _drifted(poses[i], est_xy, est_yaw - yaw[i])
        return out

    def stepper(self, first: np.ndarray, rng: np.random.Generator) -> OdometryStepper:
        """This drift applied one motion at a time from the true pose `first` (see `OdometryStepper`)."""
        return OdometryStepper(self, first, rng)

    def _integrate(self, est_xy: np.ndarray, est_yaw: float, xy0: np.ndarray, yaw0: float, xy1: np.ndarray,
                   yaw1: float, gauss: np.ndarray) -> tuple[np.ndarray, float]:
        """The odometry estimate (xy, yaw) after the true motion (xy0, yaw0) -> (xy1, yaw1), measured
        with the standard normal draws `gauss` (3,)."""
        # The true motion in the robot's frame at the previous pose, as the wheels measure it.
        c, s = math.cos(yaw0), math.sin(yaw0)
        dx, dy = xy1 - xy0
        body = np.array([c * dx + s * dy, -s * dx + c * dy])
        dist = math.hypot(dx, dy)
        dyaw = _wrap(yaw1 - yaw0)
        body = body + self.sigma_translation * dist * gauss[:2]
        dyaw += (self.sigma_yaw * abs(dyaw) + self.sigma_yaw_per_m * dist) * gauss[2]
        c, s = math.cos(est_yaw), math.sin(est_yaw)
        return est_xy + np.array([c * body[0] - s * body[1], s * body[0] + c * body[1]]), est_yaw + dyaw


class OdometryStepper:
    """`OdometryDrift` applied step by step, as a robot's odometry reports each motion when it is made.

    Fed the true poses of a trajectory one at a time, it returns bit for bit the poses
    ``drift.apply(trajectory, rng)`` gives for the whole trajectory with a generator in the same
    state: it draws the same three standard normals per motion, in the same order, and integrates
    them with the same arithmetic. A live loop (a robot driven step by step) so reports exactly the
    odometry a render of the same poses writes.

    Parameters
    ----------
    drift : OdometryDrift
    first : (4, 4) float64
        The true first pose, ``T_world_camera`` (OpenCV camera axes, world z up); it is reported
        exactly.
    rng : numpy.random.Generator
        Drawn from at every `step` only.
    """

    def __init__(self, drift: OdometryDrift, first: np.ndarray, rng: np.random.Generator) -> None:
        first = _pose(first, "OdometryStepper")
        self.drift, self.rng = drift, rng
        self._xy, self._yaw = first[:2, 3].copy(), float(_headings(first[None, :3, :3])[0])
        self._est_xy, self._est_yaw = self._xy.copy(), self._yaw
        self.pose = first.copy()

    def step(self, pose: np.ndarray) -> np.ndarray:
        """The odometry pose after the robot moved to the true `pose` ((4, 4) float64, ``T_world_camera``).

        A pose equal to the last one (a blocked step) is a motion of length 0: it still draws, as
        `OdometryDrift.apply` does for a repeated pose. Returns a new (4, 4) float64 array; `pose`
        (the attribute) holds the latest.
        """
        pose = _pose(pose, "OdometryStepper.step")
        xy, yaw = pose[:2, 3], _headings(pose[None, :3, :3])[0]
        gauss = self.rng.standard_normal(3)
        self._est_xy, self._est_yaw = self.drift._integrate(self._est_xy, self._est_yaw, self._xy, self._yaw, xy,
                                                            yaw, gauss)
        self._xy, self._yaw = xy.copy(), yaw
        self.pose = _drifted(pose, self._est_xy, self._est_yaw - yaw)
        return self.pose.copy()


def _pose(T: np.ndarray, where: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise NoiseError(f"{where}: pose is {T.shape}; expected (4, 4)")
    return T


def _drifted(pose: np.ndarray, est_xy: np.ndarray, err: float) -> np.ndarray:
    """`pose` ((4, 4)) moved to the estimated `est_xy` and turned by the heading error `err` about world z."""
    out = pose.copy()
    # Rotating about world z on the left keeps the camera's roll and pitch.
    ce, se = math.cos(err), math.sin(err)
    out[:3, :3] = np.array([[ce, -se, 0.0], [se, ce, 0.0], [0.0, 0.0, 1.0]]) @ pose[:3, :3]
    out[:2, 3] = est_xy
    return out


def _headings(R: np.ndarray) -> np.ndarray:
    """(N,) yaw about world z of each (3, 3) camera rotation: of its optical axis, or of its image-up
    axis where the camera looks straight up or down."""
    forward, up = R[:, :, 2], -R[:, :, 1]
    steep = np.hypot(forward[:, 0], forward[:, 1]) < 1e-6
    axis = np.where(steep[:, None], up, forward)
    return np.arctan2(axis[:, 1], axis[:, 0])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class NoiseConfig:
    """One optional noise model per channel; None leaves that channel clean.

    Attributes
    ----------
    depth : DepthNoise or None
        Written to depth_noisy/.
    rgb : RgbNoise or None
        Written to rgb_noisy/.
    odometry : OdometryDrift or None
        Written to poses_noisy.txt.
    detector : DetectorConfig or None
        Simulated detections, written to detections/.
    """

    depth: DepthNoise | None = None
    rgb: RgbNoise | None = None
    odometry: OdometryDrift | None = None
    detector: DetectorConfig | None = None

    @property
    def noisy(self) -> bool:
        """Whether the sensors' data is noisy: a depth, rgb or odometry model (a detector only adds
        detections beside clean data)."""
        return any(x is not None for x in (self.depth, self.rgb, self.odometry))


_REALSENSE_DEPTH = DepthNoise(kind="structured_light", baseline_m=0.050, sigma_disparity_px=0.08, subpixel_px=1 / 32,
                              edge_jump_m=0.05, edge_px=2, edge_dropout=0.6, dropout_rate=0.01)
_FEMTO_DEPTH = DepthNoise(kind="tof", sigma_m=0.002, sigma_per_m=0.001, edge_jump_m=0.05, edge_px=1,
                          edge_dropout=0.5, flying_pixels=0.3, dropout_rate=0.005)
_RGB = RgbNoise(read_sigma=2.0, shot_gain=0.5)
_DRIFT = OdometryDrift(sigma_translation=0.02, sigma_yaw=0.02, sigma_yaw_per_m=0.005)

#: Named noise settings; "none" (no noise) is the default everywhere.
NOISE_PRESETS: dict[str, NoiseConfig] = {
    "none": NoiseConfig(),
    "realsense-d435": NoiseConfig(depth=_REALSENSE_DEPTH, rgb=_RGB),
    "femto-bolt": NoiseConfig(depth=_FEMTO_DEPTH, rgb=_RGB),
    "drift": NoiseConfig(odometry=_DRIFT),
    "yolov8-like": NoiseConfig(detector=DETECTOR_PRESETS["yolov8-like"]),
    "realistic": NoiseConfig(depth=_FEMTO_DEPTH, rgb=_RGB, odometry=_DRIFT, detector=DETECTOR_PRESETS["yolov8-like"]),
}
# Every detector preset on its own, from perfect to poor, for studies of segmentation quality.
NOISE_PRESETS.update({f"detector-{k}": NoiseConfig(detector=v) for k, v in DETECTOR_PRESETS.items() if k != "yolov8-like"})

#: Each channel's models by name, for a noise spec's ``CHANNEL=NAME`` (``none`` turns a channel off).
CHANNEL_PRESETS: dict[str, dict] = {
    "depth": {"realsense-d435": _REALSENSE_DEPTH, "femto-bolt": _FEMTO_DEPTH},
    "rgb": {"default": _RGB},
    "odometry": {"drift": _DRIFT},
    "detector": DETECTOR_PRESETS,
}
_CHANNEL_TYPES = {"depth": DepthNoise, "rgb": RgbNoise, "odometry": OdometryDrift, "detector": DetectorConfig}
NOISE_SPEC_FORM = "PRESET or PRESET:CHANNEL.FIELD=VALUE,... (e.g. none:depth.kind=tof,depth.sigma_m=0.01)"


def noise_preset(name: str) -> NoiseConfig:
    """A noise preset by name (`NOISE_PRESETS`), or a noise spec: a preset with field overrides.

    A spec is ``PRESET:ITEM,ITEM,...``; an item is ``CHANNEL.FIELD=VALUE`` (a field of that
    channel's model: depth `DepthNoise`, rgb `RgbNoise`, odometry `OdometryDrift`, detector
    `DetectorConfig`; a channel the preset lacks starts from its model's defaults) or
    ``CHANNEL=NAME`` (a model of `CHANNEL_PRESETS`, or none). Items apply left to right, so a
    sweep can scale one knob of a preset. `NoiseError` names the bad preset or item and what is valid.
    """
    base, sep, rest = name.partition(":")
    config = preset_lookup("noise", base, NOISE_PRESETS)
    if not sep:
        return config
    if not rest.strip():
        raise NoiseError(f"noise {name!r}: nothing after ':'; give {NOISE_SPEC_FORM}")
    for item in rest.split(","):
        config = _override(config, item.strip(), name)
    return config


def _override(config: NoiseConfig, item: str, spec: str) -> NoiseConfig:
    """`config` with one spec item (see `noise_preset`) applied."""
    key, eq, value = item.partition("=")
    channel, dot, field = key.strip().partition(".")
    value = value.strip()
    if not eq or not value:
        raise NoiseError(f"noise {spec!r}: item {item!r} is not CHANNEL.FIELD=VALUE or CHANNEL=NAME")
    if channel not in _CHANNEL_TYPES:
        raise NoiseError(f"noise {spec!r}: unknown channel {channel!r}.{_known(channel, _CHANNEL_TYPES)}")
    if not dot:
        model = None if value == "none" else preset_lookup(channel, value, CHANNEL_PRESETS[channel])
        return dataclasses.replace(config, **{channel: model})
    cls = _CHANNEL_TYPES[channel]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if field not in fields:
        raise NoiseError(f"noise {spec!r}: {channel} has no field {field!r}.{_known(field, fields)}")
    # The default's type is the field's: kind is text, pixel counts are integers, the rest numbers.
    default = getattr(cls(), field)
    kind = str if isinstance(default, str) else int if isinstance(default, int) else float
    try:
        parsed = kind(value)
    except ValueError:
        raise NoiseError(f"noise {spec!r}: {channel}.{field} = {value!r} is not "
                         f"{'an integer' if kind is int else 'a number'}") from None
    model = getattr(config, channel) or cls()
    return dataclasses.replace(config, **{channel: dataclasses.replace(model, **{field: parsed})})


def _known(name: str, known) -> str:
    return f"{did_you_mean(name, known)} Known: {', '.join(known)}"
