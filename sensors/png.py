"""PNG files written fast and byte-stable, in two steps that may run on different threads.

`filter_up` turns an image into PNG scanlines (every row PNG's "up" filter: each byte minus the
byte above it) with numpy, in the caller; `FilteredImage.encode` deflates them with zlib and wraps
them in the PNG chunks. zlib releases the GIL while it compresses, so encodes on a thread pool
run beside a render loop (`sensors.dataset.DatasetWriter` does this). A file's bytes depend only
on its pixels and its `Deflate` settings (no metadata, no timestamps, one IDAT chunk), so they
are the same whichever thread made them and whenever.

The files are plain PNG (8-bit RGB, or 16-bit grayscale with big-endian samples as the format
wants), readable by every PNG reader (the tests read them with Pillow and with libpng, through Open3D).

Compression per kind of image (`CODECS`) trades size for speed. One 320x240 image of the 2-floor
benchmark apartment, CPU time, best of 3 on the busy 2-core development machine
(``benchmarks/rendering.py --codecs`` prints the table for every zlib level):

- rgb, zlib level 2: 2.4 ms, 57 KiB (Pillow at level 6, the writer before: 14 ms, 46 KiB; zlib
  level 9 saves 12 KiB for 50 times the time);
- depth, zlib level 2: 1.0 ms, 17 KiB (Pillow level 6: 5.0 ms, 12 KiB);
- labels, zlib's run-length strategy at level 1: 0.2 ms, 1 KiB, as small as Pillow's 0.9 ms, since
  up-filtered label rows are nearly all zeros.

A full frame (rgb, depth, semantic, instance) encodes in about 4 ms instead of 21, for 76 KiB
instead of 60.

Where speed does not matter (detection masks, exports for other pipelines, the crops an LLM is
shown), `png_bytes` writes through Pillow at its level 6, and `decode_png` reads any PNG back.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass

import numpy as np
from PIL import Image

from sensors.errors import DatasetError

#: The eight bytes every PNG file starts with.
SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: PNG filter type 2 ("up"): each byte minus the byte above it (the row above the first is zeros).
FILTER_UP = 2


@dataclass(frozen=True)
class Deflate:
    """How the scanlines are compressed.

    Attributes
    ----------
    level : int
        zlib level, 0 (stored) to 9 (smallest, slowest).
    strategy : int
        zlib strategy: ``zlib.Z_DEFAULT_STRATEGY``, ``zlib.Z_FILTERED`` or ``zlib.Z_RLE`` (run lengths only:
        fastest, and as small as any for label images, whose up-filtered rows are mostly zeros).
    """

    level: int
    strategy: int = zlib.Z_DEFAULT_STRATEGY

    def __post_init__(self) -> None:
        if isinstance(self.level, bool) or not isinstance(self.level, int) or not 0 <= self.level <= 9:
            raise ValueError(f"zlib level {self.level!r}: must be an integer 0 (stored) to 9 (smallest)")
        strategies = (zlib.Z_DEFAULT_STRATEGY, zlib.Z_FILTERED, zlib.Z_HUFFMAN_ONLY, zlib.Z_RLE, zlib.Z_FIXED)
        if self.strategy not in strategies:
            raise ValueError(f"zlib strategy {self.strategy!r}: must be one of {strategies} (zlib.Z_*)")


#: The compression of each kind of dataset image (see the module docstring for the measurements).
CODECS: dict[str, Deflate] = {"rgb": Deflate(2), "depth": Deflate(2), "label": Deflate(1, zlib.Z_RLE)}


@dataclass(frozen=True)
class FilteredImage:
    """An image as filtered PNG scanlines, ready to deflate (on any thread).

    Attributes
    ----------
    header : bytes
        The 13 bytes of the IHDR chunk: width, height, bit depth, colour type, 0, 0, 0.
    scanlines : (H, 1 + W * bytes per pixel) uint8
        Each row its filter type byte (`FILTER_UP`) then the filtered bytes; owned by this object
        (no view of the caller's image), so the caller may reuse its buffers at once.
    """

    header: bytes
    scanlines: np.ndarray

    def encode(self, codec: Deflate) -> bytes:
        """The PNG file's bytes."""
        deflater = zlib.compressobj(codec.level, zlib.DEFLATED, 15, 8, codec.strategy)
        data = deflater.compress(self.scanlines) + deflater.flush()
        return SIGNATURE + _chunk(b"IHDR", self.header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def filter_up(image: np.ndarray) -> FilteredImage:
    """PNG scanlines of an (H, W, 3) uint8 RGB or (H, W) uint16 grayscale image, every row up-filtered.

    16-bit samples are byte-swapped once to big-endian (PNG's order); the filter then runs over
    whole rows of bytes, which numpy does several times faster than pixel by pixel.
    """
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8:
        bit_depth, colour_type = 8, 2
    elif image.ndim == 2 and image.dtype == np.uint16:
        image = image.astype(">u2")
        bit_depth, colour_type = 16, 0
    else:
        raise ValueError(f"image of {image.dtype} {image.shape}: PNG writing takes (H, W, 3) uint8 RGB or "
                         f"(H, W) uint16 grayscale")
    h, w = image.shape[:2]
    if h == 0 or w == 0:
        raise ValueError(f"image of shape {image.shape}: PNG images have at least one row and one column")
    rows = np.ascontiguousarray(image).view(np.uint8).reshape(h, -1)
    scanlines = np.empty((h, 1 + rows.shape[1]), np.uint8)
    scanlines[:, 0] = FILTER_UP
    scanlines[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=scanlines[1:, 1:])  # uint8 wraps modulo 256, as the filter is defined
    return FilteredImage(struct.pack(">IIBBBBB", w, h, bit_depth, colour_type, 0, 0, 0), scanlines)


def encode_png(image: np.ndarray, codec: Deflate) -> bytes:
    """The PNG bytes of an (H, W, 3) uint8 RGB or (H, W) uint16 grayscale image (`filter_up`, then deflate)."""
    return filter_up(image).encode(codec)


#: Pillow modes of a 16-bit grayscale PNG.
MODES_16BIT = ("I;16", "I;16B", "I")


def png_bytes(image: np.ndarray) -> bytes:
    """Deterministic PNG bytes (fixed compression, no metadata) of an (H, W) uint16 or (H, W, 3) uint8 image."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG", compress_level=6)
    return buf.getvalue()


def decode_png(data: bytes, what: str) -> tuple[str, np.ndarray]:
    """(Pillow mode, pixel array) of PNG bytes; `DatasetError` naming `what` if they are not a readable PNG.

    Pillow reads 16-bit grayscale as mode "I;16" (older releases: "I", int32 holding 0..65535).
    """
    try:
        with Image.open(io.BytesIO(data), formats=["PNG"]) as im:
            im.load()
            return im.mode, np.array(im)
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as e:
        raise DatasetError(f"{what} is not a readable PNG ({e})") from None
