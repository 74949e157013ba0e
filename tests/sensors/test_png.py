"""PNG writing: every reader gets the pixels back, bytes are stable, bad images and settings are named."""

from __future__ import annotations

import io
import zlib

import numpy as np
import open3d as o3d
import pytest
from PIL import Image

from sensors.png import CODECS, SIGNATURE, Deflate, encode_png, filter_up


def images() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(4)
    depth = rng.integers(0, 65536, (23, 31), dtype=np.uint16)
    depth[3:9, 4:20] = 1234  # a flat patch, as depth and labels have
    labels = np.zeros((23, 31), np.uint16)
    labels[5:12, 7:25] = 300  # above 255: both bytes of a sample matter
    return {"rgb": rng.integers(0, 256, (23, 31, 3), dtype=np.uint8), "depth": depth, "label": labels,
            "one pixel": np.array([[65535]], np.uint16),
            "strided": rng.integers(0, 256, (10, 16, 3), dtype=np.uint8)[::2, ::3]}


@pytest.mark.parametrize("codec", [*CODECS.values(), Deflate(0), Deflate(9, zlib.Z_FILTERED)], ids=str)
def test_pillow_and_libpng_read_the_pixels_back(tmp_path, codec):
    for name, image in images().items():
        data = encode_png(image, codec)
        assert data.startswith(SIGNATURE)
        with Image.open(io.BytesIO(data)) as im:
            assert im.mode == ("RGB" if image.ndim == 3 else "I;16"), name
            assert np.array_equal(np.array(im), image), name
        path = tmp_path / f"{name}.png"
        path.write_bytes(data)
        read = np.asarray(o3d.io.read_image(str(path)))  # Open3D decodes PNGs with libpng
        assert read.dtype == image.dtype and np.array_equal(read.reshape(image.shape), image), name


def test_bytes_depend_only_on_pixels_and_codec():
    image = images()["depth"]
    same = image.copy(order="F")  # another memory layout of the same pixels
    assert encode_png(image, CODECS["depth"]) == encode_png(same, CODECS["depth"])
    assert encode_png(image, Deflate(1)) != encode_png(image, Deflate(6))
    # The header says what the pixels are: 16-bit grey, 8-bit RGB.
    assert filter_up(image).header == bytes.fromhex("0000001f 00000017 10 00 00 00 00")
    assert filter_up(images()["rgb"]).header[8:10] == bytes([8, 2])


def test_rows_are_up_filtered_bytes():
    image = np.array([[1, 258], [3, 2]], np.uint16)  # big-endian bytes: 00 01 01 02 / 00 03 00 02
    assert filter_up(image).scanlines.tolist() == [[2, 0, 1, 1, 2], [2, 0, 2, 255, 0]]


def test_bad_images_and_settings_are_named():
    with pytest.raises(ValueError, match=r"image of float32 \(2, 2\): PNG writing takes \(H, W, 3\) uint8 RGB"):
        encode_png(np.zeros((2, 2), np.float32), CODECS["depth"])
    with pytest.raises(ValueError, match=r"image of uint8 \(2, 2, 4\)"):
        encode_png(np.zeros((2, 2, 4), np.uint8), CODECS["rgb"])
    with pytest.raises(ValueError, match=r"image of shape \(0, 3\): PNG images have at least one row"):
        encode_png(np.zeros((0, 3), np.uint16), CODECS["label"])
    with pytest.raises(ValueError, match="zlib level 10: must be an integer 0"):
        Deflate(10)
    with pytest.raises(ValueError, match="zlib strategy 7: must be one of"):
        Deflate(1, 7)
