"""Render backends: pixel alignment, metric depth, exact labels, lit colour, agreement, registry.

EGL and TinyRenderer run in this process; OSMesa cannot (EGL binds this process's OpenGL first),
so it renders in a subprocess that hands its images back through an .npz file.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

from sensors.camera import Intrinsics
from sensors.errors import RendererUnavailable, SensorsError
from sensors.render.base import Light, Renderer, RenderMesh, RenderOutput
from sensors.render.lighting import LightingModel, bake, cut_along_grid
from sensors.render.pyrender_backend import EGLRenderer, OSMesaRenderer
from sensors.render.registry import RENDERERS, auto_backend, available, make_renderer

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

BACKENDS = list(RENDERERS)

# A camera with an off-centre principal point and unequal focal lengths, so that a swapped axis
# or a half-pixel offset shows.
SMALL = Intrinsics(64, 48, 50.0, 45.0, 30.3, 21.7)
QVGA = Intrinsics(320, 240, 228.5, 228.5, 159.5, 119.5)


def pose(eye, yaw_deg: float, pitch_deg: float = 0.0) -> np.ndarray:
    """(4, 4) T_world_camera, OpenCV axes, looking along `yaw_deg` (from +x, about +z), pitched up."""
    yaw, pitch = np.radians(yaw_deg), np.radians(pitch_deg)
    forward = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    T[:3, 3] = eye
    return T


def box(T_world_camera, lo, hi, semantic, instance, rgb=(180, 120, 60)) -> RenderMesh:
    """A box given by its corners in camera coordinates (OpenCV), placed in the world."""
    m = trimesh.creation.box(bounds=[lo, hi])
    v = m.vertices @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    colors = np.tile(np.array([*rgb, 255], np.uint8), (len(v), 1))
    return RenderMesh(f"box{instance}", v, np.asarray(m.faces, np.int64), colors, semantic, instance)


def camera_rect(K: Intrinsics, u0, u1, v0, v1, z):
    """Camera-frame x and y bounds of the rectangle at depth `z` that projects to [u0, u1] x [v0, v1]."""
    return (u0 - K.cx) * z / K.fx, (u1 - K.cx) * z / K.fx, (v0 - K.cy) * z / K.fy, (v1 - K.cy) * z / K.fy


def pixel_mask(K: Intrinsics, u0, u1, v0, v1) -> np.ndarray:
    """(H, W) bool: pixels whose centres fall inside [u0, u1] x [v0, v1]."""
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    return (u > u0) & (u < u1) & (v > v0) & (v < v1)


_CHILD = textwrap.dedent("""
    import json
    import sys
    import numpy as np
    from sensors.camera import Intrinsics
    from sensors.render.base import Light, RenderMesh, Texture
    from sensors.render.registry import RENDERERS

    kind, src, dst = sys.argv[1:]
    d = np.load(src)
    bounds_v, bounds_f = np.cumsum([0, *d["n_vertices"]]), np.cumsum([0, *d["n_faces"]])
    textures = [None if t is None else Texture(t[0], t[1], tuple(t[2]), t[3], t[4])
                for t in json.loads(str(d["textures"]))]
    meshes = [RenderMesh(str(i), d["vertices"][bounds_v[i]:bounds_v[i + 1]], d["faces"][bounds_f[i]:bounds_f[i + 1]],
                         d["colors"][bounds_v[i]:bounds_v[i + 1]], int(d["ids"][i, 0]), int(d["ids"][i, 1]),
                         textures[i])
              for i in range(len(d["n_vertices"]))]
    K = Intrinsics(int(d["size"][0]), int(d["size"][1]), *map(float, d["pinhole"]))
    lights = [Light(tuple(map(float, row[:3])), float(row[3]), tuple(map(float, row[4:7])),
                    None if np.isnan(row[7]) else float(row[7])) for row in d["lights"]]
    r = RENDERERS[kind](meshes, K, lights)
    outs = [r.render(T) for T in d["poses"]]
    r.close()
    np.savez(dst, name=r.name, **{f: np.stack([getattr(o, f) for o in outs])
                                  for f in ("rgb", "depth", "semantic", "instance")})
""")


def render_in_subprocess(kind, meshes, K, lights, poses, tmp_path) -> list[RenderOutput]:
    """Render `poses` with backend `kind` in a fresh Python process; returns its outputs."""
    src, dst = tmp_path / f"{kind}_in.npz", tmp_path / f"{kind}_out.npz"
    np.savez(src, vertices=np.concatenate([m.vertices for m in meshes]),
             faces=np.concatenate([m.faces for m in meshes]), colors=np.concatenate([m.colors for m in meshes]),
             n_vertices=[len(m.vertices) for m in meshes], n_faces=[len(m.faces) for m in meshes],
             ids=[(m.semantic, m.instance) for m in meshes], size=[K.width, K.height],
             pinhole=[K.fx, K.fy, K.cx, K.cy], poses=np.stack(poses),
             textures=json.dumps([None if m.texture is None else [m.texture.name, m.texture.pattern, m.texture.rgb,
                                                                  m.texture.scale, m.texture.contrast]
                                  for m in meshes]),
             lights=np.array([[*light.position, light.intensity, *light.color,
                               np.nan if light.reach is None else light.reach] for light in lights]).reshape(-1, 8))
    proc = subprocess.run([sys.executable, "-c", _CHILD, kind, str(src), str(dst)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    d = np.load(dst)
    assert str(d["name"]) == kind
    return [RenderOutput(d["rgb"][i], d["depth"][i], d["semantic"][i], d["instance"][i]) for i in range(len(poses))]


# A camera away from the origin, yawed, so the OpenCV -> OpenGL conversion is exercised.
EYE = pose([1.0, 2.0, 1.5], 30.0)


@pytest.mark.parametrize("kind", BACKENDS)
def test_box_corners_land_on_their_pixels_and_depth_is_metric(kind, render_with):
    # The front face spans u in [22.3, 42.8], v in [17.7, 30.2] at z = 2: the edges sit 0.2-0.3 px
    # from pixel centres on both sides, so any offset of 0.3 px or more changes the mask.
    x0, x1, y0, y1 = camera_rect(SMALL, 22.3, 42.8, 17.7, 30.2, 2.0)
    front = box(EYE, [x0, y0, 2.0], [x1, y1, 2.6], 3, 5)
    # A floor 1.2 m below the camera (camera y points down): depth = fy * 1.2 / (v - cy) on every row
    # below the horizon; being 20 m wide, it fills whole rows up to z = fx * 10 / (W - cx) = 14.8 m.
    floor = box(EYE, [-10.0, 1.2, 0.1], [10.0, 1.3, 30.0], 2, 0, rgb=(90, 90, 90))
    (a,), (b,) = render_with(kind, [front], SMALL, [], [EYE]), render_with(kind, [floor], SMALL, [], [EYE])
    expected = pixel_mask(SMALL, 22.3, 42.8, 17.7, 30.2)
    assert np.array_equal(a.instance == 5, expected), np.argwhere((a.instance == 5) != expected)[:5]
    assert set(np.unique(a.instance)) == {0, 5} and set(np.unique(a.semantic)) == {0, 3}
    np.testing.assert_allclose(a.depth[expected], 2.0, atol=1e-4)
    assert np.all(a.depth[~expected] == 0.0) and np.all(a.rgb[~expected] == 0)
    assert a.rgb.dtype == np.uint8 and a.depth.dtype == np.float32 and a.instance.dtype == np.uint16
    # The face towards the camera is level-facing and unlit: every pixel shows its baked colour as
    # is (no sRGB or gamma transform, no blending with the background).
    baked = np.unique(bake([front], []).colors[:, :3], axis=0)
    facing = np.unique(a.rgb[expected], axis=0)
    assert len(facing) == 1 and facing[0].tolist() in baked.tolist(), facing

    v = np.arange(SMALL.height, dtype=np.float64)
    z = SMALL.fy * 1.2 / np.where(v > SMALL.cy, v - SMALL.cy, np.nan)
    rows = np.nonzero(np.isfinite(z) & (z < 14.0))[0]
    np.testing.assert_allclose(b.depth[rows], np.repeat(z[rows, None], SMALL.width, axis=1), rtol=2e-3)
    assert np.all(b.depth[v < SMALL.cy] == 0.0) and np.all(b.semantic[v < SMALL.cy] == 0)


@pytest.mark.parametrize("kind", BACKENDS)
def test_labels_are_exact_where_boxes_overlap(kind, render_with):
    # A near box partly hides a far one; their label masks are the analytic rectangles, to the pixel.
    near = camera_rect(SMALL, 10.4, 30.6, 8.3, 26.8, 1.5)
    far = camera_rect(SMALL, 20.7, 55.2, 15.6, 40.4, 3.0)
    meshes = [box(EYE, [near[0], near[2], 1.5], [near[1], near[3], 1.9], 7, 11, rgb=(200, 40, 40)),
              box(EYE, [far[0], far[2], 3.0], [far[1], far[3], 3.5], 8, 12, rgb=(40, 200, 40))]
    (out,) = render_with(kind, meshes, SMALL, [Light((1.0, 2.0, 3.0))], [EYE])
    m_near = pixel_mask(SMALL, 10.4, 30.6, 8.3, 26.8)
    m_far = pixel_mask(SMALL, 20.7, 55.2, 15.6, 40.4) & ~m_near
    assert np.array_equal(out.instance == 11, m_near) and np.array_equal(out.instance == 12, m_far)
    assert np.array_equal(out.semantic, np.where(m_near, 7, np.where(m_far, 8, 0)))
    np.testing.assert_allclose(out.depth[m_near], 1.5, atol=1e-4)
    np.testing.assert_allclose(out.depth[m_far], 3.0, atol=1e-4)
    # The near box is red, the far one green: no pixel mixes them (no multisample resolve).
    r, g = out.rgb[..., 0].astype(int), out.rgb[..., 1].astype(int)
    assert np.all(r[m_near] > 2 * g[m_near]) and np.all(g[m_far] > 2 * r[m_far])


# --- the furnished 2-floor apartment ----------------------------------------------------------

@pytest.fixture(scope="module")
def apartment(two_floor, scene_meshes, scene_lights):
    scene = two_floor
    floors = {f.id: f for f in scene.floors}
    poses = []
    for room, yaw in zip(scene.rooms[::2], [0, 90, 180, 270, 45, 135]):
        x0, y0, x1, y1 = room.bounds
        poses.append(pose([(x0 + x1) / 2, (y0 + y1) / 2, floors[room.floor].elevation + 1.2], yaw, -15.0))
    return scene_meshes(scene), scene_lights(scene), poses, scene


@pytest.fixture(scope="module")
def apartment_frames(apartment, render_with):
    """The apartment's poses rendered by every backend that can run here."""
    meshes, lights, poses, _ = apartment
    return {kind: render_with(kind, meshes, QVGA, lights, poses) for kind, why in available().items() if why is None}


@pytest.mark.parametrize("other", ["osmesa", "tiny"])
def test_backends_agree_on_the_apartment(apartment_frames, other):
    if other not in apartment_frames:
        pytest.skip(f"{other} cannot run here: {available()[other]}")
    for i, (a, b) in enumerate(zip(apartment_frames["egl"], apartment_frames[other])):
        same_instance = np.mean(a.instance == b.instance)
        same_semantic = np.mean(a.semantic == b.semantic)
        close_depth = np.mean(np.abs(a.depth - b.depth) <= 0.01)
        print(f"egl vs {other}, pose {i}: instance equal on {same_instance:.2%}, semantic {same_semantic:.2%}, "
              f"depth within 1 cm on {close_depth:.2%}")
        assert same_instance >= 0.97 and same_semantic >= 0.97
        assert close_depth >= 0.95


def test_labels_match_ray_casting_on_the_apartment(apartment, apartment_frames):
    meshes, _, poses, _ = apartment
    V = np.concatenate([m.vertices for m in meshes])
    starts = np.cumsum([0] + [len(m.vertices) for m in meshes])
    F = np.concatenate([m.faces + s for m, s in zip(meshes, starts)])
    tri_instance = np.concatenate([np.full(len(m.faces), m.instance) for m in meshes])
    tri_semantic = np.concatenate([np.full(len(m.faces), m.semantic) for m in meshes])
    caster = trimesh.Trimesh(V, F, process=False).ray
    T = poses[1]
    u, v = np.meshgrid(np.arange(4, QVGA.width, 9), np.arange(4, QVGA.height, 9))
    rays = np.stack([(u.ravel() - QVGA.cx) / QVGA.fx, (v.ravel() - QVGA.cy) / QVGA.fy, np.ones(u.size)], axis=1)
    where, ray, tri = caster.intersects_location(np.tile(T[:3, 3], (len(rays), 1)), rays @ T[:3, :3].T,
                                                 multiple_hits=False)
    z = (where - T[:3, 3]) @ T[:3, :3][:, 2]
    hit_instance, hit_semantic, hit_depth = (np.zeros(len(rays)) for _ in range(3))
    hit_instance[ray], hit_semantic[ray], hit_depth[ray] = tri_instance[tri], tri_semantic[tri], z
    for kind, frames in apartment_frames.items():
        out = frames[1]
        px = (v.ravel(), u.ravel())
        agree = np.mean((out.instance[px] == hit_instance) & (out.semantic[px] == hit_semantic))
        depth_ok = np.mean(np.abs(out.depth[px] - hit_depth) < 1e-3)
        print(f"{kind}: labels equal to ray casting at {agree:.2%} of {len(rays)} pixels, depth within 1 mm at "
              f"{depth_ok:.2%}")
        assert agree >= 0.99 and depth_ok >= 0.99


def test_labels_are_mesh_ids_and_depth_zero_means_no_label(apartment, apartment_frames):
    meshes = apartment[0]
    pairs = {(m.semantic, m.instance) for m in meshes} | {(0, 0)}
    for kind, frames in apartment_frames.items():
        for out in frames:
            seen = set(zip(out.semantic.ravel().tolist(), out.instance.ravel().tolist()))
            assert seen <= pairs, (kind, seen - pairs)
            assert np.array_equal(out.depth == 0, out.semantic == 0), kind


def test_rgb_is_lit_not_flat(apartment, apartment_frames):
    # EGL and OSMesa interpolate the baked corner colours across faces; TinyRenderer approximates
    # that in 8 steps per face (its colour atlas), so it shows somewhat fewer distinct colours.
    min_colours = {"egl": 100, "osmesa": 100, "tiny": 50}
    scene = apartment[3]
    wall = next(c.id for c in scene.categories if c.name == "wall")
    for kind, frames in apartment_frames.items():
        for i, out in enumerate(frames):
            luma = out.rgb.astype(np.float64) @ [0.299, 0.587, 0.114]
            on_wall = luma[out.semantic == wall]
            colours = len(np.unique(out.rgb.reshape(-1, 3), axis=0))
            spread = np.percentile(on_wall, 95) - np.percentile(on_wall, 5) if on_wall.size else 0.0
            print(f"{kind} pose {i}: {colours} distinct colours, wall luma p5-p95 spread {spread:.0f}")
            assert colours >= min_colours[kind] and on_wall.size > 1000 and spread >= 15, (kind, i)


@pytest.mark.parametrize("kind", ["egl", "tiny"])
def test_depth_is_zero_looking_out_of_the_scene(kind, apartment, render_with):
    meshes, lights, _, _ = apartment
    # From 3 m beside the building, looking away from it, level, then from above the roof, looking up.
    away, up = pose([-3.0, 5.0, 1.5], 180.0), pose([3.6, 5.5, 7.0], 0.0, 80.0)
    for out in render_with(kind, meshes, QVGA, lights, [away, up]):
        assert np.all(out.depth == 0) and np.all(out.instance == 0) and np.all(out.rgb == 0)


# --- baked lighting ---------------------------------------------------------------------------

def world_box(lo, hi, semantic=1, instance=0, rgb=(200, 200, 200)) -> RenderMesh:
    m = trimesh.creation.box(bounds=[lo, hi])
    return RenderMesh("box", np.asarray(m.vertices), np.asarray(m.faces, np.int64),
                      np.tile(np.array([*rgb, 255], np.uint8), (len(m.vertices), 1)), semantic, instance)


def test_cutting_into_cells_keeps_a_box_closed():
    b = world_box([-0.37, 0.12, 0.0], [1.91, 0.24, 2.7])
    V, F, C, G = cut_along_grid(b.vertices, b.faces, b.colors.astype(float), np.zeros(len(b.faces), np.int64), 0.5)
    cut = trimesh.Trimesh(V, F, process=False)
    # Watertight with shared vertex indices: every new vertex is shared by both faces of its edge.
    assert len(F) > 10 * len(b.faces) and cut.is_watertight and cut.is_winding_consistent
    assert cut.area == pytest.approx(trimesh.creation.box(bounds=[[-0.37, 0.12, 0.0], [1.91, 0.24, 2.7]]).area)
    assert cut.volume == pytest.approx(2.28 * 0.12 * 2.7)
    tri = V[F]
    assert np.all(np.ptp(tri, axis=1) <= 0.5 + 1e-9)


def test_a_lamp_does_not_light_through_a_wall():
    # Two rooms on one floor, split by a wall at x in [0, 0.1]; the lamp hangs in the left room.
    floor = world_box([-4.0, -3.0, -0.1], [4.0, 3.0, 0.0], 2)
    wall = world_box([0.0, -3.0, 0.0], [0.1, 3.0, 2.7], 1)
    lit = bake([floor, wall], [Light((-2.0, 0.0, 2.45))])
    dark = bake([floor, wall], [])
    assert np.array_equal(lit.positions, dark.positions)
    tri = lit.positions.reshape(-1, 3, 3)
    up = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2] > 0
    on_floor = np.repeat((lit.face_group == 1) & up & np.isclose(tri[:, 0, 2], 0.0), 3)
    x = lit.positions[:, 0]
    left, right = on_floor & (x < -0.5), on_floor & (x > 0.5)
    gain = lit.colors[:, 0].astype(int) - dark.colors[:, 0]
    assert gain[left].min() > 20 and np.all(gain[right] == 0)
    wall_faces = np.repeat(lit.face_group == 0, 3)
    assert np.all(gain[wall_faces & (x > 0.05)] == 0) and gain[wall_faces & (x < 0.05)].max() > 40



def test_a_bake_on_one_thread_gives_the_colours_of_one_on_three():
    # Five lamps: batches of 3 and 2 on three threads, one at a time on one; summed in lamp order either way.
    floor = world_box([-4.0, -3.0, -0.1], [4.0, 3.0, 0.0], 2)
    lamps = [Light((x, 0.5 * x, 2.4)) for x in (-3.0, -1.5, 0.0, 1.5, 3.0)]
    one, three = bake([floor], lamps, threads=1, reuse=False), bake([floor], lamps, threads=3, reuse=False)
    assert np.array_equal(one.colors, three.colors) and one.colors[:, 0].max() > bake([floor], []).colors[:, 0].max()
    for bad in (0, 1.5, True):
        with pytest.raises(SensorsError, match=f"bake threads = {bad!r}: must be an integer >= 1"):
            bake([floor], lamps, threads=bad)


def test_a_bake_of_the_same_inputs_is_kept_and_any_change_lights_again():
    floor = world_box([-2.0, -1.5, -0.1], [2.0, 1.5, 0.0], 2)
    lamp = Light((0.5, 0.25, 2.4))
    first = bake([floor], [lamp])
    again = bake([floor], [Light(np.array([0.5, 0.25, 2.4]))])  # the same lamp, its position an array
    assert again is first and not first.colors.flags.writeable and not first.positions.flags.writeable
    fresh = bake([floor], [lamp], reuse=False)
    assert fresh is not first and np.array_equal(fresh.colors, first.colors)
    # A change to anything the bake reads lights the scene again: a lamp 1e-9 m away, its tint, a
    # vertex, a colour, a label, the model.
    moved = Light(np.array([0.5, 0.25, 2.4]) + [0.0, 0.0, 1e-9])
    recoloured = dataclasses.replace(floor, colors=np.asarray(floor.colors).copy())
    recoloured.colors[0, 0] ^= 1
    shifted = dataclasses.replace(floor, vertices=np.asarray(floor.vertices) + [1e-9, 0.0, 0.0])
    variants = {"moved lamp": lambda: bake([floor], [moved]),
                "tint": lambda: bake([floor], [dataclasses.replace(lamp, color=(1.0, 0.9, 0.8))]),
                "vertex": lambda: bake([shifted], [lamp]), "colour": lambda: bake([recoloured], [lamp]),
                "label": lambda: bake([dataclasses.replace(floor, semantic=3)], [lamp]),
                "model": lambda: bake([floor], [lamp], LightingModel(ambient=0.3))}
    for what, variant in variants.items():
        kept = bake([floor], [lamp])  # the one handed out again, were the change not in the digest
        assert variant() is not kept, what


# --- errors and the registry ------------------------------------------------------------------

def test_osmesa_refuses_a_process_where_egl_is_initialised():
    with EGLRenderer([], SMALL):
        pass
    with pytest.raises(RendererUnavailable) as err:
        OSMesaRenderer([], SMALL)
    assert str(err.value).startswith("OpenGL is already initialised for 'egl' in this process; OSMesa needs a "
                                     "process of its own")
    with pytest.raises(RendererUnavailable, match="already initialised for 'egl'"):
        make_renderer("osmesa", [], SMALL)


@pytest.mark.parametrize("kind, library, package", [("osmesa", "libOSMesa", "libosmesa6"),
                                                     ("egl", "libEGL", "libegl1 libgl1-mesa-dri")])
def test_a_missing_library_is_named_with_its_package(kind, library, package):
    # In a fresh process whose dynamic loader refuses the library, as on a machine without it.
    code = textwrap.dedent(f"""
        import ctypes
        load = ctypes.CDLL.__init__
        def refuse(self, name, *a, **k):
            if name and {library!r} in str(name):
                raise OSError(str(name) + ": cannot open shared object file: No such file or directory")
            load(self, name, *a, **k)
        ctypes.CDLL.__init__ = refuse
        from sensors.camera import Intrinsics
        from sensors.errors import RendererUnavailable
        from sensors.render.registry import RENDERERS
        try:
            RENDERERS[{kind!r}]([], Intrinsics(16, 16, 8.0, 8.0, 7.5, 7.5))
        except RendererUnavailable as exc:
            print(exc)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout
    assert f"{library}.so" in out and "cannot be loaded" in out and f"apt-get install {package}" in out, out


def test_unknown_renderer_suggests_the_closest():
    with pytest.raises(SensorsError, match=r"unknown renderer 'osmsa'\. Did you mean 'osmesa'\?"):
        make_renderer("osmsa", [], SMALL)


def test_bad_arguments_name_the_value():
    with pytest.raises(SensorsError, match="znear=0.5, zfar=0.1"):
        EGLRenderer([], SMALL, znear=0.5, zfar=0.1)
    with EGLRenderer([], SMALL) as r, pytest.raises(SensorsError, match="shape \\(3, 3\\)"):
        r.render(np.eye(3))


def test_auto_probes_only_the_first_backend_that_works():
    # In a fresh process: a probe is a Python with pyrender started, so auto must not probe osmesa and
    # tiny when egl works (all three at once cost seconds of CPU on every render).
    code = textwrap.dedent("""
        from sensors.camera import Intrinsics
        from sensors.render import registry
        with registry.make_renderer("auto", [], Intrinsics(16, 16, 8.0, 8.0, 7.5, 7.5)) as r:
            print(r.name, sorted(registry._probed))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "egl ['egl']", out.stdout + out.stderr


def test_available_reports_all_three_and_auto_picks_egl_here():
    reasons = available()
    print(reasons)
    assert set(reasons) == set(RENDERERS)
    assert all(r is None or (isinstance(r, str) and r) for r in reasons.values())
    assert reasons["egl"] is None and reasons["tiny"] is None
    assert auto_backend() == "egl"
    with make_renderer("auto", [], SMALL) as r:
        assert r.name == "egl" and isinstance(r, Renderer)
        out = r.render(EYE)
    assert out.rgb.shape == (48, 64, 3) and np.all(out.depth == 0)
