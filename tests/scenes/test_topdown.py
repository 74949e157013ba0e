import io

import matplotlib.image as mpimg
import numpy as np

from scenes.topdown import ROOM_COLORS, render_map


def test_map_is_a_readable_png(two_floor):
    png = render_map(two_floor)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(io.BytesIO(png))
    h, w = img.shape[:2]
    assert w > h > 300  # two floors side by side
    assert len(np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    assert render_map(two_floor) == png  # same scene, same bytes
    assert len(ROOM_COLORS) == 19
