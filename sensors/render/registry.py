"""Render backends by name, and ``auto``: the first of egl, osmesa, tiny that works here.

Whether a backend works is found by rendering one triangle with it in a short subprocess:
probing in-process would bind this process's PyOpenGL to the probed platform for good (EGL and
OSMesa exclude each other within a process, see `sensors.render.pyrender_backend`), and a failed
EGL probe would then also rule out OSMesa. Each backend is probed at most once per process and
its result cached; ``auto`` probes in its order and stops at the first that works (a probe is a
Python with pyrender started: seconds of CPU, which three at once spent on every render), and
`probe_ahead` starts its first probe while the caller does other work.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from sensors.camera import Intrinsics
from sensors.errors import RendererUnavailable, unknown_name_error
from sensors.render.base import Light, Renderer, RenderMesh
from sensors.render.pyrender_backend import EGLRenderer, OSMesaRenderer, opengl_platform_in_use
from sensors.render.tiny import TinyRenderer

logger = logging.getLogger(__name__)

#: Backend classes by name, in the order ``auto`` tries them.
RENDERERS: dict[str, type] = {"egl": EGLRenderer, "osmesa": OSMesaRenderer, "tiny": TinyRenderer}

#: Every name `make_renderer` takes: ``auto`` and the backends (the CLI's choices).
RENDERER_NAMES: tuple[str, ...] = ("auto", *RENDERERS)

_OPENGL = {"egl", "osmesa"}
_PROBE_TIMEOUT_S = 120.0
_probed: dict[str, str | None] = {}


def available(refresh: bool = False) -> dict[str, str | None]:
    """Which backends can render on this machine.

    Parameters
    ----------
    refresh : bool
        Probe again instead of returning this process's cached result.

    Returns
    -------
    dict
        Per backend name (egl, osmesa, tiny): None if it rendered a test triangle correctly in a
        fresh process, else the reason it did not. EGL and OSMesa cannot share a process, so
        both being None does not mean both can be used in this one (`auto_backend` accounts
        for that).
    """
    _probed.update(_probe([name for name in RENDERERS if refresh or name not in _probed]))
    return {name: _probed[name] for name in RENDERERS}


def auto_backend() -> str:
    """The backend ``auto`` picks: the first of egl, osmesa, tiny that works and that this
    process can still use (an OpenGL platform other than the one already initialised cannot).

    Raises
    ------
    RendererUnavailable
        If none can, with each one's reason.
    """
    return next(_candidates())


def make_renderer(kind: str, meshes: Sequence[RenderMesh], intrinsics: Intrinsics, lights: Sequence[Light] = (),
                  **kw) -> Renderer:
    """Build a renderer.

    Parameters
    ----------
    kind : str
        "egl", "osmesa", "tiny", or "auto" (see `auto_backend`; its `name` says which was picked).
    meshes, intrinsics, lights
        As the backends take them.
    **kw
        Backend keyword arguments (znear, zfar, threads: of the lighting bake).

    Raises
    ------
    SensorsError
        For an unknown `kind`, suggesting the closest known one.
    RendererUnavailable
        If the backend (for "auto": every backend) cannot start here.
    """
    if kind == "auto":
        reasons = {}
        for name in _candidates():
            try:
                renderer = RENDERERS[name](meshes, intrinsics, lights, **kw)
            except RendererUnavailable as exc:
                reasons[name] = str(exc)
                continue
            logger.info("auto renderer: using %r (the first of %s that starts here)", name, ", ".join(RENDERERS))
            return renderer
        raise RendererUnavailable("no render backend could start: "
                                  + "; ".join(f"{k}: {v}" for k, v in reasons.items()))
    if kind not in RENDERERS:
        raise unknown_name_error("renderer", kind, RENDERER_NAMES)
    return RENDERERS[kind](meshes, intrinsics, lights, **kw)


def _candidates() -> Iterator[str]:
    """Backends that work here and in this process, in auto order, each probed only once the ones
    before it were taken or failed; raises when none is left."""
    in_use = opengl_platform_in_use()
    reasons = {}
    for name in RENDERERS:
        if name not in _probed:
            _probed.update(_probe([name]))
        reason = _probed[name]
        if reason is None and name in _OPENGL and in_use is not None and in_use != name:
            reason = f"OpenGL is already initialised for {in_use!r} in this process"
        if reason is None:
            yield name
        else:
            logger.debug("auto renderer: skipping %r: %s", name, reason)
            reasons[name] = reason
    if len(reasons) == len(RENDERERS):
        raise RendererUnavailable("no render backend works here: "
                                  + "; ".join(f"{k}: {v}" for k, v in reasons.items()))


def probe_ahead(kind: str = "auto") -> None:
    """Start the probe that `make_renderer(kind)` will need, without waiting for it: a caller with
    other work before its render (generating the scene) gets the verdict for free. Only ``auto``
    probes (its first backend not yet probed); a backend named is started without one."""
    name = next((n for n in RENDERERS if n not in _probed), None) if kind == "auto" else None
    if name in _OPENGL and name not in _running:
        _running[name] = _start(name)


#: Probes started ahead (`probe_ahead`) and not yet read, by backend name.
_running: dict[str, subprocess.Popen] = {}


def _start(name: str) -> subprocess.Popen:
    src = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.Popen(
        [sys.executable, "-c", f"from sensors.render.registry import _probe_child; _probe_child({name!r})"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _probe(names: list[str]) -> dict[str, str | None]:
    """The probe verdict of each of `names` (None: works), probed side by side."""
    procs = {name: _running.pop(name, None) or _start(name) for name in names}
    out: dict[str, str | None] = {}
    for name, proc in procs.items():
        try:
            stdout, stderr = proc.communicate(timeout=_PROBE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            out[name] = f"the probe did not finish within {_PROBE_TIMEOUT_S:.0f} s"
            continue
        lines = [ln for ln in stdout.splitlines() if ln.startswith("probe:")]
        verdict = lines[-1].removeprefix("probe:").strip() if lines else ""
        if proc.returncode == 0 and verdict == "ok":
            out[name] = None
        else:
            tail = stderr.strip().splitlines()[-1:] if stderr.strip() else []
            out[name] = verdict or f"the probe exited with status {proc.returncode}" + (f": {tail[0]}" if tail else "")
    return out


def _probe_child(name: str) -> None:
    """Render one triangle with backend `name` and print ``probe: ok`` or ``probe: <why not>``."""
    mesh = RenderMesh("probe", np.array([[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [0.0, 1.0, 2.0]]),
                      np.array([[0, 2, 1]]), np.full((3, 4), 200, np.uint8), 7, 9)
    try:
        renderer = RENDERERS[name]([mesh], Intrinsics(16, 16, 8.0, 8.0, 7.5, 7.5))
        out = renderer.render(np.eye(4))
        renderer.close()
    except Exception as exc:
        print(f"probe: {exc if isinstance(exc, RendererUnavailable) else f'{type(exc).__name__}: {exc}'}", flush=True)
        sys.exit(1)
    centre = (int(out.semantic[8, 8]), int(out.instance[8, 8]), round(float(out.depth[8, 8]), 3))
    if centre != (7, 9, 2.0):
        print(f"probe: rendered a test triangle wrongly (centre pixel semantic, instance, depth = {centre}, "
              "expected (7, 9, 2.0))", flush=True)
        sys.exit(1)
    print("probe: ok", flush=True)
