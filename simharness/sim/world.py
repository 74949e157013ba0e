"""A pybullet world built from a scene: what the robot can bump into, and what its camera sees.

A `World` holds two layers of static bodies in one pybullet DIRECT client:

* the solid layer, a set of boxes (`Obstacle`) the robot's cylinder is checked against: wall
  boxes from ``scene.walls``, floor plates, door frames, open door leaves and the closed front
  door, stair flights,
  stairwell railings, a stairwell blocker over each upper floor's opening (so nothing drives into
  the hole), and the oriented bounding box of every object that stands on the floor or hangs on a
  wall. Items standing on or in other objects are left out: their supports already block them.
  Occupancy grids are rasterised from the same boxes.
* the ray layer: every render mesh of the scene (`simharness.sim.scene_render.render_meshes`) as an
  exact triangle mesh, so `World.ray_depth` sees what a renderer draws, not the boxes.

Each obstacle belongs to one floor, and a robot on a floor is checked against that floor's
obstacles only (the flight of steps, which rises into the storey above, is covered there by the
stairwell blocker).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial.transform import Rotation
from shapely.geometry import Polygon

from scenes.model import Scene
from sensors.camera import Intrinsics
from sensors.quiet import import_pybullet
from simharness.errors import HarnessError, UsageError
from simharness.sim.robot import RobotConfig
from simharness.sim.scene_render import render_meshes

pybullet = import_pybullet()

#: Rays per rayTestBatch call. pybullet refuses more than 16384 and, given exactly 16384, answers
#: only 16383 of them (3.2.7), so batches stay below that.
RAY_BATCH = 16000
#: Rays from which a batch is cast on every core: below it, starting the threads costs more than they save
#: (a planner's view test casts a few hundred).
_THREADED_RAYS = 2000
#: Poses `first_collision` screens per array operation.
_POSE_BATCH = 2048
# Collision filter groups. Rays are cast in pybullet's default group (1), so both layers accept
# group 1, and a ray's mask picks the layer it may hit.
_SOLID, _RAYS, _DEFAULT = 4, 2, 1


@dataclass(frozen=True)
class Obstacle:
    """One static box of the solid layer.

    Attributes
    ----------
    name : str
        What it is: ``"F0/wall/3"``, ``"F1/stairwell/S0"``, an object id such as ``"O17"``.
    kind : str
        ``"wall"``, ``"floor"``, ``"door"``, ``"stairs"``, ``"rail"``, ``"stairwell"`` or ``"object"``.
    floor_index : int
        The floor whose robot it blocks.
    center : (3,) float64
        Box centre, metres, world.
    half_extents : (3,) float64
        Half side lengths in the box's own frame (m).
    rotation : (3, 3) float64
        Orientation of the box's frame in the world (identity for axis-aligned structure).
    """

    name: str
    kind: str
    floor_index: int
    center: np.ndarray
    half_extents: np.ndarray
    rotation: np.ndarray

    def corners(self) -> np.ndarray:
        """(8, 3) world coordinates of the box's corners."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        return (signs * self.half_extents) @ self.rotation.T + self.center

    def footprint(self) -> Polygon:
        """Its outline projected onto the floor (world xy)."""
        return shapely.convex_hull(shapely.MultiPoint(self.corners()[:, :2]))


class World:
    """The static pybullet world of `scene`; a context manager, `close` frees the client.

    Parameters
    ----------
    scene : Scene
        The apartment, with its structure and object meshes.
    margin : float
        Poses closer than this to an obstacle count as colliding (m); it keeps planned paths off
        surfaces instead of grazing them.
    """

    def __init__(self, scene: Scene, *, margin: float = 0.01) -> None:
        if not margin >= 0:
            raise UsageError(f"world margin = {margin!r}: must be >= 0 metres")
        self.scene = scene
        self.margin = float(margin)
        self._floor_of = {f.id: f.index for f in scene.floors}
        self._elevation = {f.index: f.elevation for f in scene.floors}
        self.obstacles: tuple[Obstacle, ...] = tuple(_obstacles(scene, self._floor_of))
        self._client: int | None = pybullet.connect(pybullet.DIRECT)
        self._robots: dict[tuple[float, float], int] = {}
        self._bodies: list[int] = []
        for ob in self.obstacles:
            shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=ob.half_extents.tolist(),
                                                  physicsClientId=self._client)
            body = pybullet.createMultiBody(0, shape, basePosition=ob.center.tolist(),
                                            baseOrientation=_quat(ob.rotation), physicsClientId=self._client)
            pybullet.setCollisionFilterGroupMask(body, -1, _SOLID, _DEFAULT, physicsClientId=self._client)
            self._bodies.append(body)
        # The ray layer is one body: a ray then walks one triangle tree instead of the broad phase's
        # boxes of every mesh and then each mesh's own tree (40% less work per ray), and it meets the
        # same triangles, so it hits the same first point.
        meshes = render_meshes(scene)
        if meshes:
            offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
            vertices = np.concatenate([m.vertices for m in meshes])
            faces = np.concatenate([np.asarray(m.faces) + o for m, o in zip(meshes, offsets)])
            shape = pybullet.createCollisionShape(
                pybullet.GEOM_MESH, vertices=vertices.tolist(), indices=faces.reshape(-1).tolist(),
                flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=self._client)
            body = pybullet.createMultiBody(0, shape, physicsClientId=self._client)
            pybullet.setCollisionFilterGroupMask(body, -1, _RAYS, _DEFAULT, physicsClientId=self._client)
        # Per floor: indices of the obstacles a robot there can touch (floor plates excluded, as it
        # stands on them) and their world AABBs, for a cheap broad phase before pybullet.
        self._near: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._footprints: dict[tuple[int, float], shapely.Geometry] = {}
        for f in scene.floors:
            idx = np.array([i for i, ob in enumerate(self.obstacles)
                            if ob.floor_index == f.index and ob.kind != "floor"], int)
            boxes = np.array([[c.min(axis=0), c.max(axis=0)] for c in (self.obstacles[i].corners() for i in idx)])
            self._near[f.index] = (idx, boxes.reshape(-1, 2, 3))

    # -- lifetime -----------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self._client is not None:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _cid(self) -> int:
        if self._client is None:
            raise HarnessError("the world is closed; create a new World(scene)")
        return self._client

    def elevation(self, floor_index: int) -> float:
        """Height of the floor surface of floor `floor_index` (m)."""
        if floor_index not in self._elevation:
            raise UsageError(f"floor_index = {floor_index!r}: the scene has floors {sorted(self._elevation)}")
        return self._elevation[floor_index]

    # -- the robot ----------------------------------------------------------------------------

    def collisions(self, x: float, y: float, yaw: float, floor_index: int, robot: RobotConfig) -> list[str]:
        """Names of the obstacles a robot at (x, y, yaw) on floor `floor_index` collides with.

        The robot is a cylinder of ``robot.radius`` and ``robot.height`` standing on the floor;
        an obstacle closer than `margin` counts. Empty when the pose is free.
        """
        cid = self._cid()
        z0 = self.elevation(floor_index)
        idx, boxes = self._near[floor_index]
        reach = robot.radius + self.margin
        lo = np.array([x - reach, y - reach, z0])
        hi = np.array([x + reach, y + reach, z0 + robot.height])
        hit = np.all((boxes[:, 0] <= hi) & (boxes[:, 1] >= lo), axis=1)
        if not hit.any():
            return []
        body = self._robot_body(robot)
        pybullet.resetBasePositionAndOrientation(
            body, [x, y, z0 + robot.height / 2], [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)], physicsClientId=cid)
        return [self.obstacles[i].name for i in idx[hit]
                if pybullet.getClosestPoints(body, self._bodies[i], self.margin, physicsClientId=cid)]

    def robot_collides(self, x: float, y: float, yaw: float, floor_index: int, robot: RobotConfig) -> bool:
        """Whether a robot at (x, y, yaw) (m, rad, world) on floor `floor_index` hits the static world."""
        return bool(self.collisions(x, y, yaw, floor_index, robot))

    def _robot_body(self, robot: RobotConfig) -> int:
        key = (robot.radius, robot.height)
        if key not in self._robots:
            cid = self._cid()
            shape = pybullet.createCollisionShape(pybullet.GEOM_CYLINDER, radius=robot.radius, height=robot.height,
                                                  physicsClientId=cid)
            body = pybullet.createMultiBody(0, shape, basePosition=[0.0, 0.0, -100.0], physicsClientId=cid)
            # Out of every group: rays never see the robot.
            pybullet.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=cid)
            self._robots[key] = body
        return self._robots[key]

    def footprints(self, floor_index: int, robot: RobotConfig | None = None) -> shapely.Geometry:
        """Union of the floor outlines (world xy) of the obstacles a robot on that floor can touch.

        Those are the boxes of floor `floor_index` that overlap the robot's height band, floor
        plates excepted; ``robot=None`` is ``RobotConfig()``.
        """
        robot = robot or RobotConfig()
        key = (floor_index, robot.height)
        if key not in self._footprints:  # the obstacles never change: a floor's union is made once
            z0 = self.elevation(floor_index)
            idx, boxes = self._near[floor_index]
            band = (boxes[:, 0, 2] < z0 + robot.height) & (boxes[:, 1, 2] > z0)
            self._footprints[key] = shapely.union_all([self.obstacles[i].footprint() for i in idx[band]])
        return self._footprints[key]

    def occupancy(self, floor_index: int, resolution: float = 0.05, inflate: float | None = None, *,
                  robot: RobotConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Occupancy grid of one floor, rasterised from the solid layer.

        An obstacle counts when its box overlaps the robot's height band above the floor; a cell
        is occupied when its centre lies within `inflate` of one.

        Parameters
        ----------
        floor_index : int
        resolution : float
            Cell size (m).
        inflate : float or None
            Growth of the obstacles (m); ``None`` is the robot's radius, 0 the bare footprints.
        robot : RobotConfig or None
            The robot whose height band and radius count; ``None`` is ``RobotConfig()``.

        Returns
        -------
        grid : (ny, nx) bool
            True where occupied; row i, column j is the cell centred at
            ``origin + ((j + 0.5) * resolution, (i + 0.5) * resolution)``.
        origin : (2,) float64
            World xy of the grid's lower-left corner: the floor's outer wall bounds.
        """
        robot = robot or RobotConfig()
        inflate = robot.radius if inflate is None else inflate
        if not resolution > 0:
            raise UsageError(f"occupancy resolution = {resolution!r}: must be > 0 metres")
        if not inflate >= 0:
            raise UsageError(f"occupancy inflate = {inflate!r}: must be >= 0 metres")
        shapes = self.footprints(floor_index, robot)
        walls = [w.aabb for w in self.scene.walls if self._floor_of[w.floor] == floor_index]
        origin = np.min([a[0][:2] for a in walls], axis=0)
        top = np.max([a[1][:2] for a in walls], axis=0)
        nx, ny = (int(math.ceil(v)) for v in (top - origin) / resolution)
        if inflate > 0:
            shapes = shapes.buffer(inflate, quad_segs=16)
        shapely.prepare(shapes)  # the same answers, several times faster over a whole grid
        gx, gy = np.meshgrid(origin[0] + (np.arange(nx) + 0.5) * resolution,
                             origin[1] + (np.arange(ny) + 0.5) * resolution)
        return shapely.intersects_xy(shapes, gx, gy), origin

    def clearance(self, floor_index: int, resolution: float = 0.05, cap: float = 1.0, *,
                  robot: RobotConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Exact distance from each cell centre of the `occupancy` grid to the nearest obstacle.

        The obstacles are those `footprints` holds; a robot of ``robot.radius`` collides at a cell
        centre exactly when its distance is at most ``robot.radius + margin``.

        Returns
        -------
        gap : (ny, nx) float64
            Metres from the cell's centre to the nearest obstacle footprint (0 inside one), at most
            `cap`; same cells as `occupancy`.
        origin : (2,) float64
            World xy of the grid's lower-left corner, as `occupancy` gives it.
        """
        robot = robot or RobotConfig()
        if not (resolution > 0 and cap > 0):
            raise UsageError(f"clearance resolution = {resolution!r}, cap = {cap!r}: both must be > 0 metres")
        shape, origin = self.occupancy(floor_index, resolution, 0.0, robot=robot)
        gap = np.full(shape.shape, float(cap))
        z0 = self.elevation(floor_index)
        idx, boxes = self._near[floor_index]
        for i in idx[(boxes[:, 0, 2] < z0 + robot.height) & (boxes[:, 1, 2] > z0)]:
            ob = self.obstacles[i]
            xy = ob.corners()[:, :2]
            # Only the cells within `cap` of the box's outline can change.
            c0, r0 = np.maximum(np.floor((xy.min(axis=0) - cap - origin) / resolution).astype(int), 0)
            c1, r1 = np.minimum(np.ceil((xy.max(axis=0) + cap - origin) / resolution).astype(int) + 1,
                                gap.shape[::-1])
            if r1 <= r0 or c1 <= c0:
                continue
            gx, gy = np.meshgrid(origin[0] + (np.arange(c0, c1) + 0.5) * resolution,
                                 origin[1] + (np.arange(r0, r1) + 0.5) * resolution)
            gap[r0:r1, c0:c1] = np.minimum(gap[r0:r1, c0:c1], _footprint_distance(ob, gx, gy))
        return gap, origin

    # -- the camera ---------------------------------------------------------------------------

    def cast_rays(self, origins: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cast rays against the render meshes (the ray layer), in batches pybullet accepts.

        Parameters
        ----------
        origins, targets : (N, 3) float
            Ray start and end points, metres, world.

        Returns
        -------
        hit : (N,) bool
            Whether the ray hit a surface between its ends.
        positions : (N, 3) float64
            World position of the first hit (0 where none).
        normals : (N, 3) float64
            Surface normal at the hit, world (0 where none).
        """
        cid = self._cid()
        origins = np.asarray(origins, float).reshape(-1, 3)
        targets = np.asarray(targets, float).reshape(-1, 3)
        if origins.shape != targets.shape:
            raise UsageError(f"cast_rays: {len(origins)} origins but {len(targets)} targets; give one target per ray")
        hit = np.zeros(len(origins), bool)
        pos = np.zeros((len(origins), 3))
        nrm = np.zeros((len(origins), 3))
        for s in range(0, len(origins), RAY_BATCH):
            batch = slice(s, s + RAY_BATCH)
            n = len(origins[batch])
            out = pybullet.rayTestBatch(origins[batch].tolist(), targets[batch].tolist(), collisionFilterMask=_RAYS,
                                        numThreads=0 if n >= _THREADED_RAYS else 1, physicsClientId=cid)
            if len(out) != n:
                raise HarnessError(f"pybullet answered {len(out)} of {n} rays in a batch")
            found = np.flatnonzero([r[0] >= 0 for r in out])
            if len(found):
                hit[s + found] = True
                pos[s + found] = [out[k][3] for k in found]
                nrm[s + found] = [out[k][4] for k in found]
        return hit, pos, nrm

    def ray_depth(self, T_world_camera: np.ndarray, intrinsics: Intrinsics, stride: int = 1, *,
                  zfar: float = 30.0) -> np.ndarray:
        """A depth image by ray casting through pixel centres, for checking rendered depth.

        Parameters
        ----------
        T_world_camera : (4, 4) float
            Camera pose, OpenCV axes (x right, y down, z forward).
        intrinsics : Intrinsics
            The camera (its size, focal lengths and principal point).
        stride : int
            Sample every `stride`-th pixel in each direction, starting at pixel (0, 0).
        zfar : float
            Far plane (m): as a renderer's, depth is 0 where nothing lies within it.

        Returns
        -------
        (ceil(H / stride), ceil(W / stride)) float32
            Depth (z in the camera frame, m) of pixel ``(v * stride, u * stride)``, 0 for no hit:
            comparable with a rendered ``depth[::stride, ::stride]``.
        """
        if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
            raise UsageError(f"ray_depth stride = {stride!r}: must be a positive integer")
        if not zfar > 0:
            raise UsageError(f"ray_depth zfar = {zfar!r}: must be > 0 metres")
        T = np.asarray(T_world_camera, float)
        if T.shape != (4, 4):
            raise UsageError(f"ray_depth T_world_camera has shape {T.shape}; expected (4, 4)")
        v, u = np.mgrid[0:intrinsics.height:stride, 0:intrinsics.width:stride]
        # Directions with unit z in the camera frame: casting them to z = zfar ends on the far plane.
        d = np.stack([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy,
                      np.ones(u.shape)], axis=-1).reshape(-1, 3)
        origins = np.broadcast_to(T[:3, 3], d.shape)
        hit, pos, _ = self.cast_rays(origins, origins + (d * zfar) @ T[:3, :3].T)
        depth = np.where(hit, (pos - T[:3, 3]) @ T[:3, 2], 0.0)
        return depth.reshape(u.shape).astype(np.float32)


def first_collision(world: World, poses: np.ndarray, floor_index: int, robot: RobotConfig) -> tuple[int, list[str]] | None:
    """The index of the first of `poses` that collides and what it hits (`World.collisions`), or None.

    `poses` is (n, 3) float: x, y (m) and yaw (rad), world. The broad phase of every pose is
    one array operation, so only the poses near an obstacle's box reach pybullet.
    """
    z0 = world.elevation(floor_index)
    _, boxes = world._near[floor_index]
    reach = robot.radius + world.margin
    poses = np.asarray(poses, float).reshape(-1, 3)
    boxes = boxes[(boxes[:, 0, 2] <= z0 + robot.height) & (boxes[:, 1, 2] >= z0)]
    for start in range(0, len(poses), _POSE_BATCH):
        x, y = (poses[start:start + _POSE_BATCH, k, None] for k in (0, 1))
        near = ((boxes[:, 0, 0] <= x + reach) & (boxes[:, 1, 0] >= x - reach)
                & (boxes[:, 0, 1] <= y + reach) & (boxes[:, 1, 1] >= y - reach)).any(axis=1)
        for i in np.flatnonzero(near) + start:
            hits = world.collisions(float(poses[i, 0]), float(poses[i, 1]), float(poses[i, 2]), floor_index, robot)
            if hits:
                return int(i), hits
    return None


def _quat(R: np.ndarray) -> list[float]:
    """pybullet's xyzw quaternion of a rotation matrix (scipy uses the same order)."""
    if np.array_equal(R, _EYE):  # structure boxes, most of a world: scipy's answer, without scipy
        return list(_EYE_QUAT)
    return Rotation.from_matrix(R).as_quat().tolist()


_EYE = np.eye(3)
_EYE_QUAT = tuple(Rotation.from_matrix(_EYE).as_quat().tolist())


def _obstacles(scene: Scene, floor_of: dict[str, int]) -> list[Obstacle]:
    """Every box of the solid layer, in a fixed order (structure by floor, then objects)."""
    out: list[Obstacle] = []
    eye = np.eye(3)

    def aligned(name: str, kind: str, floor: int, lo, hi) -> Obstacle:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        return Obstacle(name, kind, floor, (lo + hi) / 2, (hi - lo) / 2, eye)

    floors = {f.index: f for f in scene.floors}
    flights = {k: [s.aabb for s in scene.stairs if scene.room(s.rooms[0]).floor == floors[k].id] for k in floors}
    for k, f in sorted(floors.items()):
        for n, w in enumerate(w for w in scene.walls if floor_of[w.floor] == k):
            out.append(aligned(f"{f.id}/wall/{n}", "wall", k, *w.aabb))
        for part in ("floor", "door"):
            # Floors are keyed per material ("F0/floor/oak_parquet"): every key of the category counts.
            keys = [key for key in scene.structure_meshes
                    if key.split("/")[0] == f.id and scene.structure_category(key) == part]
            boxes = sorted((b for key in keys for b in _boxes(scene, key)), key=lambda b: tuple(b[0]) + tuple(b[1]))
            for n, (lo, hi) in enumerate(boxes):
                out.append(aligned(f"{f.id}/{part}/{n}", part, k, lo, hi))
        for s in (s for s in scene.stairs if scene.room(s.rooms[0]).floor == f.id):
            out.append(aligned(f"{f.id}/stairs/{s.id}", "stairs", k, *s.aabb))
        # The stairs mesh holds the steps (inside their flight's box) and the stairwell railings.
        rails = [b for b in _boxes(scene, f"{f.id}/stairs") if not any(_inside(b, a) for a in flights[k])]
        for n, (lo, hi) in enumerate(rails):
            out.append(aligned(f"{f.id}/rail/{n}", "rail", k, lo, hi))
        for s in (s for s in scene.stairs if scene.room(s.rooms[1]).floor == f.id):
            below = floors[k - 1]
            (x0, y0), (x1, y1) = s.opening
            out.append(aligned(f"{f.id}/stairwell/{s.id}", "stairwell", k, (x0, y0, below.elevation + below.height),
                               (x1, y1, f.elevation + f.height)))
    room_floor = {r.id: floor_of[r.floor] for r in scene.rooms}
    for o in scene.objects:
        if o.support in ("floor", "wall"):
            T = o.T_world_object
            out.append(Obstacle(o.id, "object", room_floor[o.room], T[:3, 3].copy(), np.asarray(o.extents, float) / 2,
                                T[:3, :3].copy()))
    return out


def _footprint_distance(ob: Obstacle, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Metres from world points (`x`, `y`, any shape) to the floor outline of `ob` (0 inside)."""
    R = ob.rotation
    if abs(R[2, 2] - 1.0) > 1e-9:  # tilted: its outline is the hull of the corners
        return shapely.distance(ob.footprint(), shapely.points(x, y))
    # Upright: a rectangle of the box's half extents in its own frame.
    u = (x - ob.center[0]) * R[0, 0] + (y - ob.center[1]) * R[1, 0]
    v = (x - ob.center[0]) * R[0, 1] + (y - ob.center[1]) * R[1, 1]
    return np.hypot(np.maximum(np.abs(u) - ob.half_extents[0], 0.0), np.maximum(np.abs(v) - ob.half_extents[1], 0.0))


def _boxes(scene: Scene, key: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The axis-aligned boxes a merged structure mesh is made of, as (lo, hi) corners."""
    if key not in scene.structure_meshes:
        return []
    mesh = scene.structure_meshes[key]
    # The parts are the mesh's pieces connected through shared edges (what trimesh's `split` finds,
    # without building a mesh per part: only each part's vertices are needed).
    faces, adjacency = mesh.faces, mesh.face_adjacency
    n = len(faces)
    count, label = csgraph.connected_components(
        sparse.coo_matrix((np.ones(len(adjacency)), (adjacency[:, 0], adjacency[:, 1])), shape=(n, n)), directed=False)
    order = np.argsort(label, kind="stable")
    out = []
    for part in np.split(order, np.flatnonzero(np.diff(label[order])) + 1):
        v = mesh.vertices[np.unique(faces[part])]
        lo, hi = v.min(axis=0), v.max(axis=0)
        at_corner = np.isclose(v, lo, atol=1e-6) | np.isclose(v, hi, atol=1e-6)
        if not at_corner.all():
            raise HarnessError(f"structure mesh {key!r}: a part with bounds {lo.round(3).tolist()}-"
                               f"{hi.round(3).tolist()} is not an axis-aligned box; the world builds its collision "
                               "boxes from the parts of the structure meshes, which must all be boxes")
        out.append((lo, hi))
    return sorted(out, key=lambda b: tuple(b[0]) + tuple(b[1]))


def _inside(box: tuple[np.ndarray, np.ndarray], aabb) -> bool:
    lo, hi = np.asarray(aabb[0], float), np.asarray(aabb[1], float)
    return bool(np.all(box[0] >= lo - 1e-6) and np.all(box[1] <= hi + 1e-6))

