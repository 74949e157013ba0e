"""Textures and lights: patterns that show, labels and depth untouched by them, lights that vary.

OSMesa renders in a subprocess (see test_render.py, whose helpers these tests share).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

from scenes.errors import UnknownNameError
from sensors.errors import SensorsError
from sensors.render.base import Light, RenderMesh, Texture
from sensors.render.lighting import LightingModel, bake, color_temperature
from sensors.render.registry import RENDERERS
from sensors.render.textures import NEUTRAL, PERIOD, PATTERNS, TILE_PX, atlas_uv, build_atlas, texels
from test_render import QVGA, pose

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

BACKENDS = list(RENDERERS)
OAK = Texture("oak_parquet", "planks", (182, 136, 88), 0.9, 0.35)
TILES = Texture("white_tiles", "tiles", (228, 228, 222), 0.3, 0.3)
CARPET = Texture("beige_carpet", "noise", (196, 178, 150), 0.2, 0.2)
# Looking down at the floor from 1.2 m, so the lower half of the image is all floor.
DOWN = pose([0.3, 0.2, 1.2], 20.0, -35.0)


def floor_box(tex: Texture | None, rgb=(182, 136, 88), semantic=2) -> RenderMesh:
    m = trimesh.creation.box(bounds=[[-5.0, -5.0, -0.1], [5.0, 5.0, 0.0]])
    colors = np.tile(np.array([*rgb, 255], np.uint8), (len(m.vertices), 1))
    return RenderMesh("F0/floor", np.asarray(m.vertices), np.asarray(m.faces, np.int64), colors, semantic, 0, tex)


# --- the patterns ------------------------------------------------------------------------------

@pytest.mark.parametrize("tex", [OAK, TILES, CARPET], ids=lambda t: t.pattern)
def test_a_tile_keeps_the_mean_colour_and_wraps_around(tex):
    tile = texels(tex)
    assert tile.shape == (TILE_PX, TILE_PX, 3) and tile.dtype == np.uint8
    np.testing.assert_allclose(tile.reshape(-1, 3).mean(axis=0), NEUTRAL, atol=0.5)
    assert tile.std() > 5.0
    # Periodic: the step from the last column (row) to the first is no bigger than a typical step.
    t = tile.astype(np.float64)
    for axis in (0, 1):
        steps = np.abs(np.diff(t, axis=axis)).mean()
        wrap = np.abs(np.take(t, 0, axis=axis) - np.take(t, -1, axis=axis)).mean()
        assert wrap < 3 * steps + 1, (axis, wrap, steps)


def test_a_texture_is_the_same_bytes_in_every_process():
    # Seeded by the material's name through crc32, not Python's salted hash().
    code = textwrap.dedent("""
        import hashlib
        from sensors.render.base import Texture
        from sensors.render.textures import texels
        print(hashlib.sha256(texels(Texture("oak_parquet", "planks", (182, 136, 88), 0.9, 0.35)).tobytes()).hexdigest())
    """)
    runs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                           env={**os.environ, "PYTHONHASHSEED": str(seed)}).stdout.strip() for seed in (1, 2)}
    assert runs == {hashlib.sha256(texels(OAK).tobytes()).hexdigest()}
    other = dataclasses.replace(OAK, name="walnut_parquet")
    assert not np.array_equal(texels(other), texels(OAK))


def test_unknown_pattern_and_bad_values_are_named():
    with pytest.raises(SensorsError, match=r"unknown pattern 'plank'\. Did you mean 'planks'\? Known: plain, planks"):
        Texture("x", "plank", (1, 2, 3))
    with pytest.raises(SensorsError, match=r"scale 0.0 m and contrast 0.2"):
        Texture("x", "tiles", (1, 2, 3), 0.0, 0.2)
    with pytest.raises(SensorsError, match=r"rgb \(1, 2, 300\)"):
        Texture("x", "tiles", (1, 2, 300))
    with pytest.raises(SensorsError, match=r"lighting cell 0.3 m: must lie in \[0.05, 2\] and divide the texture"):
        LightingModel(cell=0.3)
    assert set(PATTERNS) == {"plain", "planks", "tiles", "noise"}


def test_uv_maps_each_face_into_its_own_tile_by_its_normal():
    atlas = build_atlas([OAK, TILES])
    h, w = atlas.image.shape[:2]
    # A floor triangle in the period [2, 4) x [0, 2) and a wall triangle (normal x) in y, z.
    floor = np.array([[[2.0, 0.0, 0.0], [2.5, 0.0, 0.0], [2.5, 0.5, 0.0]]])
    wall = np.array([[[1.0, 4.5, 0.0], [1.0, 5.0, 0.0], [1.0, 5.0, 0.5]]])
    uv = atlas_uv(np.concatenate([floor, wall]), np.array([0, 1]), atlas)
    col, row = uv[..., 0] * w, (1.0 - uv[..., 1]) * h
    x0, y0 = atlas.origins[0]
    np.testing.assert_allclose(col[0], x0 + np.array([0.0, 0.25, 0.25]) * TILE_PX, atol=1e-3)
    np.testing.assert_allclose(row[0], y0 + (1.0 - np.array([0.0, 0.0, 0.25])) * TILE_PX, atol=1e-3)
    x1, y1 = atlas.origins[1]
    np.testing.assert_allclose(col[1], x1 + np.array([0.25, 0.5, 0.5]) * TILE_PX, atol=1e-3)
    np.testing.assert_allclose(row[1], y1 + (1.0 - np.array([0.0, 0.0, 0.25])) * TILE_PX, atol=1e-3)
    assert np.array_equal(atlas.image[y1:y1 + TILE_PX, x1:x1 + TILE_PX], texels(TILES))


def test_the_bake_cuts_textured_faces_within_one_period():
    baked = bake([floor_box(OAK), floor_box(None, semantic=3)], [])
    assert baked.textures == (OAK,)
    tri = baked.positions.reshape(-1, 3, 3).astype(np.float64)
    cell = np.floor(tri.mean(axis=1) / PERIOD)
    assert np.all((tri >= cell[:, None] * PERIOD - 1e-6) & (tri <= (cell[:, None] + 1) * PERIOD + 1e-6))
    group_semantic = baked.groups[baked.face_group, 0]
    assert set(baked.face_texture[group_semantic == 2]) == {0} and set(baked.face_texture[group_semantic == 3]) == {-1}


# --- rendering ---------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["egl", "osmesa"])
@pytest.mark.parametrize("tex", [OAK, TILES, CARPET], ids=lambda t: t.pattern)
def test_a_textured_floor_shows_its_pattern(kind, tex, render_with):
    # No lamps: the untextured floor is one flat colour, so all variance is the pattern's.
    (flat,) = render_with(kind, [floor_box(None, tex.rgb)], QVGA, [], [DOWN])
    (textured,) = render_with(kind, [floor_box(tex, tex.rgb)], QVGA, [], [DOWN])
    region = (slice(QVGA.height // 2, None), slice(None))
    assert np.all(flat.semantic[region] == 2)
    luma = [o.rgb[region].astype(np.float64) @ [0.299, 0.587, 0.114] for o in (flat, textured)]
    # Fine detail too (grain, grout, fibres), not just one shade per lighting cell: the mean step
    # between neighbouring pixels.
    detail = np.abs(np.diff(luma[1], axis=1)).mean()
    print(f"{kind} {tex.pattern}: luma std flat {luma[0].std():.2f}, textured {luma[1].std():.2f}, "
          f"means {luma[0].mean():.1f} / {luma[1].mean():.1f}, neighbour step {detail:.2f}")
    assert len(np.unique(flat.rgb[region].reshape(-1, 3), axis=0)) == 1 and luma[1].std() > 4.0
    assert detail > 0.6
    assert abs(luma[1].mean() - luma[0].mean()) < 6.0  # the pattern keeps the mean colour
    assert np.array_equal(flat.depth, textured.depth) and np.array_equal(flat.semantic, textured.semantic)


@pytest.mark.parametrize("textured_first", [True, False])
def test_coincident_faces_take_the_label_of_the_first_in_face_order(textured_first, render_with):
    # Two floors on the same vertices tie at exactly the same depth everywhere. The pass draws the
    # untextured faces before the textured ones; the labels must still be the first mesh's, as a
    # pass over the faces in their order gives, whichever of the two carries the texture.
    first, second = floor_box(OAK, semantic=5), floor_box(None, semantic=6)
    if not textured_first:
        first, second = dataclasses.replace(first, texture=None), dataclasses.replace(second, texture=OAK)
    (out,) = render_with("egl", [first, second], QVGA, [Light((0.0, 0.0, 2.4))], [DOWN])
    floor = out.depth > 0
    assert floor[QVGA.height // 2:].all() and np.all(out.semantic[floor] == 5)


def test_tiny_draws_the_mean_colour_of_a_texture(render_with):
    (flat,) = render_with("tiny", [floor_box(None)], QVGA, [], [DOWN])
    (textured,) = render_with("tiny", [floor_box(OAK)], QVGA, [], [DOWN])
    assert np.array_equal(flat.rgb, textured.rgb) and np.array_equal(flat.depth, textured.depth)


@pytest.fixture(scope="module")
def textured_apartment(two_floor, scene_meshes, scene_lights):
    """The 2-floor apartment with its floors keyed by material as LAYOUT writes them
    ("F0/floor/<material>"), the poses of test_render's apartment, and flat copies of its meshes."""
    scene = dataclasses.replace(two_floor)
    first = {}
    for r in scene.rooms:
        first.setdefault(r.floor, r.floor_material)
    scene.structure_meshes = {
        (f"{k}/{first[k.split('/')[0]]}" if len(k.split("/")) == 2 and k.endswith("/floor") else k): v
        for k, v in two_floor.structure_meshes.items()}
    floors = {f.id: f for f in scene.floors}
    poses = []
    for room, yaw in zip(scene.rooms[::3], [0, 90, 180, 270]):
        x0, y0, x1, y1 = room.bounds
        poses.append(pose([(x0 + x1) / 2, (y0 + y1) / 2, floors[room.floor].elevation + 1.2], yaw, -25.0))
    meshes = scene_meshes(scene)
    return scene, meshes, [dataclasses.replace(m, texture=None) for m in meshes], scene_lights(scene), poses


def test_render_meshes_gives_floors_and_objects_their_materials(textured_apartment, material_texture):
    texture = material_texture
    scene, meshes, _, _, _ = textured_apartment
    by_name = {m.name: m for m in meshes}
    floor = next(k for k in scene.structure_meshes if "/floor/" in k)
    assert by_name[floor].texture == texture(floor.split("/")[2]) and by_name[floor].texture is not None
    wall = next(k for k in scene.structure_meshes if k.split("/")[1] == "wall")
    assert by_name[wall].texture is None
    for o in scene.objects:
        assert by_name[o.id].texture == texture(o.material)
    assert texture("oak_parquet") == Texture("oak_parquet", "planks", (182, 136, 88), 0.9, 0.35)
    assert texture("sage_paint") is None and texture("metal") is None
    with pytest.raises(UnknownNameError, match="oak_parqet"):
        texture("oak_parqet")


@pytest.fixture(scope="module")
def textured(textured_apartment, render_with):
    """textured(kind): that backend's frames of the textured apartment, rendered on first request; the
    tests that only read them share one renderer per backend."""
    _, meshes, _, lights, poses = textured_apartment
    frames = {}

    def of(kind):
        if kind not in frames:
            frames[kind] = render_with(kind, meshes, QVGA, lights, poses)
        return frames[kind]

    return of


@pytest.mark.parametrize("kind", BACKENDS)
def test_labels_and_depth_are_the_same_with_and_without_textures(kind, textured_apartment, textured, render_with):
    _, meshes, flat, lights, poses = textured_apartment
    plain = render_with(kind, flat, QVGA, lights, poses)
    floor = next(m.semantic for m in meshes if m.texture is not None and m.instance == 0)
    changed = seen = 0
    for a, b in zip(textured(kind), plain):
        assert np.array_equal(a.semantic, b.semantic) and np.array_equal(a.instance, b.instance)
        assert np.array_equal(a.depth, b.depth)
        on_floor = a.semantic == floor
        changed += np.count_nonzero(np.any(a.rgb != b.rgb, axis=-1)[on_floor])
        seen += np.count_nonzero(on_floor)
    print(f"{kind}: the texture changed the colour of {changed} of {seen} floor pixels")
    assert seen > 10000
    if kind == "tiny":
        assert changed == 0
    else:
        assert changed > 0.5 * seen


@pytest.mark.parametrize("other", ["osmesa", "tiny"])
def test_backends_agree_on_the_textured_apartment(other, textured):
    for a, b in zip(textured("egl"), textured(other)):
        assert np.mean(a.instance == b.instance) >= 0.97 and np.mean(a.semantic == b.semantic) >= 0.97
        assert np.mean(np.abs(a.depth - b.depth) <= 0.01) >= 0.95
        if other == "osmesa":
            # Both are Mesa: the same textured colours, up to rounding along edges.
            assert np.mean(np.abs(a.rgb.astype(int) - b.rgb).max(axis=-1) <= 2) >= 0.97


@pytest.mark.parametrize("kind", ["egl", "tiny"])
def test_rgb_is_the_same_bytes_for_the_same_scene(kind, textured_apartment, textured, render_with):
    """A second renderer of the same scene, built from scratch (bake, atlas, draws), draws the same bytes."""
    _, meshes, _, lights, poses = textured_apartment
    again = render_with(kind, meshes, QVGA, lights, poses[:2])
    assert len(again) == 2
    for a, b in zip(textured(kind)[:2], again):
        assert a.rgb.tobytes() == b.rgb.tobytes()


# --- lights ------------------------------------------------------------------------------------

def test_colour_temperature_is_warm_or_cool_at_unit_luminance():
    warm, white, cool = color_temperature(2700.0), color_temperature(4500.0), color_temperature(6500.0)
    np.testing.assert_allclose(white, (1.0, 1.0, 1.0), atol=1e-9)
    assert warm[0] > warm[1] > warm[2] and cool[2] > cool[1] > cool[0]
    for tint in (warm, cool):
        assert np.dot(tint, [0.2126, 0.7152, 0.0722]) == pytest.approx(1.0)
    with pytest.raises(SensorsError, match=r"colour temperature 500.0 K: must lie in \[1000, 40000\]"):
        color_temperature(500.0)


def test_a_lamp_colour_tints_what_it_lights():
    floor = floor_box(None, (200, 200, 200))
    warm = bake([floor], [Light((0.0, 0.0, 2.0), 1.0, color_temperature(2700.0))]).colors.astype(int)
    cool = bake([floor], [Light((0.0, 0.0, 2.0), 1.0, color_temperature(6500.0))]).colors.astype(int)
    p = bake([floor], []).positions
    near = (p[:, 2] > -0.05) & (np.linalg.norm(p[:, :2], axis=1) < 3.0)
    assert near.sum() > 100
    assert np.all(warm[near, 0] > warm[near, 2] + 10) and np.all(cool[near, 2] > cool[near, 0] + 5)
    with pytest.raises(SensorsError, match="intensity >= 0"):
        bake([floor], [Light((0.0, 0.0, 2.0), -1.0)])
    # A light's own reach: nothing beyond it is lit.
    short = bake([floor], [Light((0.0, 0.0, 2.0), 1.0, reach=2.5)]).colors.astype(int)
    dark = bake([floor], []).colors.astype(int)
    far = (p[:, 2] > -0.05) & (np.linalg.norm(p - [0.0, 0.0, 2.0], axis=1) > 2.5)
    assert far.sum() > 100 and np.array_equal(short[far], dark[far]) and np.any(short[near] > dark[near] + 20)
