"""Descriptor backends by name: ``builtin`` (no weights) and ``onnx:PATH`` (an image encoder).

`DESCRIPTORS` registers each by the part of its spec before the first colon; the CLI and
`BuildConfig.descriptor` take the forms of `DESCRIPTOR_NAMES`.
"""

from __future__ import annotations

from collections.abc import Callable

from sg_pipeline.descriptors.base import Descriptor
from sg_pipeline.descriptors.builtin import BuiltinDescriptor
from sg_pipeline.errors import ConfigError, did_you_mean


def _builtin(arg: str) -> Descriptor:
    if arg:
        raise ConfigError(f"descriptor 'builtin:{arg}': builtin takes no argument; give builtin")
    return BuiltinDescriptor()


def _onnx(arg: str) -> Descriptor:
    # onnxruntime loads only when an ONNX descriptor is asked for.
    from sg_pipeline.descriptors.onnx_encoder import OnnxImageEncoder

    if not arg:
        raise ConfigError("descriptor 'onnx:' has no model path; expected onnx:PATH, e.g. onnx:clip-vit-b32.onnx")
    return OnnxImageEncoder(arg)


#: Descriptor factories by the part of the spec before its first colon; each takes the rest.
DESCRIPTORS: dict[str, Callable[[str], Descriptor]] = {"builtin": _builtin, "onnx": _onnx}

#: The specs `make_descriptor` takes, as help and errors show them.
DESCRIPTOR_NAMES: tuple[str, ...] = ("builtin", "onnx:PATH")


def make_descriptor(spec: str) -> Descriptor:
    """The descriptor named by `spec` (``builtin`` or ``onnx:PATH``).

    Raises
    ------
    ConfigError
        An unknown spec (with the nearest known one), a missing path, or what the backend rejects.
    """
    kind, _, arg = str(spec).partition(":")
    if kind not in DESCRIPTORS:
        raise ConfigError(f"unknown descriptor {spec!r}.{did_you_mean(kind, DESCRIPTORS)} "
                          f"Known: {', '.join(DESCRIPTOR_NAMES)}")
    return DESCRIPTORS[kind](arg)
