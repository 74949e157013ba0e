"""Statistics over many generated homes, and the realism table: how far they are from real homes.

`SceneStats` gathers counts from `Scene` records (mergeable, so seeds can be generated in worker
processes); `realism` turns them into `Figure` rows, each beside its realism target and the
Stanford 3D Scene Graph reference (`scenes.reference`). Definitions:

- a floor's door graph: its rooms as nodes, doors and open-plan openings as edges (entrances and
  stairs left out, two doors between the same rooms one edge); it has a loop when it has a cycle;
  a pure star is a tree in which one room is adjacent to all others (floors of 3 or more rooms);
- distinct floor shapes: isomorphism classes of door graphs (room types ignored) per 100 floors;
- en-suite: a bathroom with a door to a bedroom or a child's room;
- open plan: a dwelling with a kitchen and a living room where an ``"opening"`` joins a kitchen,
  dining room, living room, lobby or corridor to a kitchen, dining room or living room;
- non-rectangular: polygon area differs from its bounding box's by more than 1% (a floor's
  polygon is its outline in ``plan["outlines"]``); aspect ratio: bounding-box long side / short side;
- windows: of the rooms with an exterior wall (a polygon edge along the floor's outline, within
  half a wall thickness), the share that has a window;
- object figures count only the reference's own object classes (no desks, shelves, counters);
- furniture: a dining chair (within `DINING_REACH` of a dining table) faces the table's centre,
  a TV in a room with a couch faces the nearest couch, each within `FACING_TOLERANCE_DEG`; a bed
  has its back (the head end, -y of its frame) within `BED_WALL_GAP` of a wall box.

Figures whose records the scenes lack (door kinds, windows, floor outlines) are None: "n/a". A
spec that fails to generate is counted (the ``failed_seeds`` row) rather than ending the table.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from shapely.geometry import LineString, Point, Polygon, box

from scenes.apartment import generate
from scenes.errors import ScenesError
from scenes.model import Scene
from scenes.reference import REFERENCE_CLASSES, Reference, reference
from scenes.spec import ApartmentSpec

SPARSE_TYPES = ("corridor", "staircase", "closet")  # left out of the furnished-room mean
FULL_ROOM = 10  # a room with this many reference-class objects is "full"
DINING_REACH = 0.75  # m from a dining table's footprint: the chairs of its group
FACING_TOLERANCE_DEG = 30.0
BED_WALL_GAP = 0.02  # m
EXTERIOR_EDGE_MIN = 0.3  # m of a room edge along the outline that make it an exterior wall
OPEN_PLAN_AREAS = frozenset({"kitchen", "dining_room", "living_room"})
HALLS = frozenset({"lobby", "corridor"})
SLEEPING = frozenset({"bedroom", "childs_room"})


@dataclass
class SceneStats:
    """Counts gathered from scenes; derived numbers are properties and `realism` rows."""

    scenes: int = 0
    room_types: Counter = field(default_factory=Counter)
    objects_per_room: dict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    counted_per_room: list[int] = field(default_factory=list)  # reference-class objects, per room
    categories: Counter = field(default_factory=Counter)
    rooms_with: dict[str, Counter] = field(default_factory=lambda: defaultdict(Counter))  # category -> type -> rooms
    multifunctional: int = 0
    floors: Counter = field(default_factory=Counter)
    room_counts: list[int] = field(default_factory=list)
    aspects: list[float] = field(default_factory=list)
    rooms_non_rect: int = 0
    floor_count: int = 0
    floors_with_outline: int = 0
    floors_non_rect: int = 0
    floors_loop: int = 0
    floors_star_eligible: int = 0
    floors_star: int = 0
    shapes: list[nx.Graph] = field(default_factory=list)  # one representative per isomorphism class
    bathrooms: int = 0
    ensuite: int = 0
    have_door_kinds: bool = False
    kitchen_living: int = 0
    open_plan: int = 0
    ground_floors: int = 0
    ground_with_entrance: int = 0
    have_windows: bool = False
    exterior_rooms: int = 0
    exterior_with_window: int = 0
    dining_chairs: int = 0
    dining_chairs_off: int = 0
    tvs_with_couch: int = 0
    tvs_off: int = 0
    beds: int = 0
    beds_off_wall: int = 0
    failed: list[tuple[int, str]] = field(default_factory=list)  # (seed, error) of specs that did not generate

    def add(self, scene: Scene) -> None:
        self.scenes += 1
        self.floors[len(scene.floors)] += 1
        self.room_counts.append(len(scene.rooms))
        per_room = Counter(o.room for o in scene.objects)
        counted = Counter(o.room for o in scene.objects if o.category in REFERENCE_CLASSES)
        cats_in = defaultdict(set)
        for o in scene.objects:
            self.categories[o.category] += 1
            cats_in[o.room].add(o.category)
        for r in scene.rooms:
            self.room_types[r.label] += 1
            self.objects_per_room[r.label].append(per_room[r.id])
            self.counted_per_room.append(counted[r.id])
            self.multifunctional += r.multifunctional
            for c in cats_in[r.id]:
                self.rooms_with[c][r.label] += 1
            x0, y0, x1, y1 = r.bounds
            short, long = sorted((x1 - x0, y1 - y0))
            self.aspects.append(long / short if short > 0 else math.inf)
            self.rooms_non_rect += _non_rectangular(r.polygon)
        self._add_layout(scene)
        self._add_furniture(scene)

    def merge(self, other: SceneStats) -> None:
        """Add the counts of `other` (gathered from other scenes) to these."""
        for name, value in vars(other).items():
            mine = getattr(self, name)
            if name == "shapes":
                for g in value:
                    _add_shape(self.shapes, g)
            elif name in ("objects_per_room", "rooms_with"):
                for k, v in value.items():
                    mine[k] += v
            elif isinstance(value, bool):
                setattr(self, name, mine or value)
            elif isinstance(value, (Counter, list)):
                mine += value
            else:
                setattr(self, name, mine + value)

    def _add_layout(self, scene: Scene) -> None:
        labels = {r.id: r.label for r in scene.rooms}
        kinds = [getattr(d, "kind", None) for d in scene.doors]
        if any(k is not None for k in kinds):
            self.have_door_kinds = True
        outlines = scene.plan.get("outlines")
        windows = getattr(scene, "windows", None)
        windowed = {w.room for w in windows} if windows is not None else set()
        if windows is not None and outlines is not None:
            self.have_windows = True
        half_wall = float(scene.spec.get("wall_thickness", 0.12)) / 2
        for f in scene.floors:
            self.floor_count += 1
            rooms = [r for r in scene.rooms if r.floor == f.id]
            g = nx.Graph()
            g.add_nodes_from(r.id for r in rooms)
            for d, kind in zip(scene.doors, kinds):
                if d.floor == f.id and kind != "entrance" and all(i in g for i in d.rooms):
                    g.add_edge(*d.rooms)
            n = g.number_of_nodes()
            if g.number_of_edges() > n - nx.number_connected_components(g):
                self.floors_loop += 1
            if n >= 3:
                self.floors_star_eligible += 1
                self.floors_star += nx.is_tree(g) and max(dict(g.degree).values()) == n - 1
            _add_shape(self.shapes, g)
            if f.index == 0 and self.have_door_kinds:
                self.ground_floors += 1
                self.ground_with_entrance += any(
                    k == "entrance" and d.floor == f.id for d, k in zip(scene.doors, kinds))
            if outlines is not None and f.index < len(outlines):
                outline = outlines[f.index]
                self.floors_with_outline += 1
                self.floors_non_rect += _non_rectangular(outline)
                if windows is not None:
                    ring = Polygon(outline).exterior.buffer(half_wall + 0.01, cap_style="flat")
                    for r in rooms:
                        if _exterior(r.polygon, ring):
                            self.exterior_rooms += 1
                            self.exterior_with_window += r.id in windowed
        for r in scene.rooms:
            if r.label == "bathroom":
                self.bathrooms += 1
                self.ensuite += any(
                    r.id in d.rooms and labels.get(_other(d.rooms, r.id)) in SLEEPING
                    for d, k in zip(scene.doors, kinds) if k != "entrance")
        present = set(labels.values())
        if self.have_door_kinds and {"kitchen", "living_room"} <= present:
            self.kitchen_living += 1
            self.open_plan += any(
                k == "opening" and _open_plan_pair(labels.get(d.rooms[0]), labels.get(d.rooms[1]))
                for d, k in zip(scene.doors, kinds))

    def _add_furniture(self, scene: Scene) -> None:
        by_room = defaultdict(list)
        for o in scene.objects:
            by_room[o.room].append(o)
        walls = defaultdict(list)
        for w in scene.walls:
            (x0, y0, _), (x1, y1, _) = w.aabb
            walls[w.floor].append(box(x0, y0, x1, y1))
        floor_of = {r.id: r.floor for r in scene.rooms}
        for rid, objs in by_room.items():
            tables = [o for o in objs if o.category == "dining table"]
            couches = [o for o in objs if o.category == "couch"]
            for o in objs:
                if o.category == "chair" and tables:
                    t = min(tables, key=lambda t: _footprint(t).distance(_point(o)))
                    if _footprint(t).distance(_point(o)) <= DINING_REACH:
                        self.dining_chairs += 1
                        self.dining_chairs_off += not _faces(o, t)
                elif o.category == "tv" and couches:
                    self.tvs_with_couch += 1
                    c = min(couches, key=lambda c: float(np.linalg.norm(_xy(c) - _xy(o))))
                    self.tvs_off += not _faces(o, c)
                elif o.category == "bed":
                    self.beds += 1
                    back = _back_edge(o)
                    near = min((back.distance(w) for w in walls[floor_of.get(rid)]), default=math.inf)
                    self.beds_off_wall += near > BED_WALL_GAP

    @property
    def rooms(self) -> int:
        return sum(self.room_types.values())

    @property
    def furnished_mean(self) -> float:
        """Mean objects per room, corridors, staircases and closets excluded."""
        counts = [n for t, ns in self.objects_per_room.items() if t not in SPARSE_TYPES for n in ns]
        return float(np.mean(counts)) if counts else 0.0

    @property
    def furnished_median(self) -> float:
        counts = [n for t, ns in self.objects_per_room.items() if t not in SPARSE_TYPES for n in ns]
        return float(np.median(counts)) if counts else 0.0

    def room_type_shares(self) -> dict[str, float]:
        n = max(self.rooms, 1)
        return {t: k / n for t, k in self.room_types.items()}

    def object_rooms(self, category: str) -> dict[str, float]:
        """Share of the rooms holding `category` by room type."""
        by_type = self.rooms_with.get(category, Counter())
        n = sum(by_type.values())
        return {t: k / n for t, k in by_type.items()} if n else {}

    def indicative(self, top: int = 15, min_rooms: int = 5) -> list[tuple[str, str, float, int]]:
        """(category, most likely room type, P(type | category), rooms holding it), best first."""
        rows = []
        for cat, by_type in self.rooms_with.items():
            n = sum(by_type.values())
            if n < min_rooms:
                continue
            best, k = max(sorted(by_type.items()), key=lambda kv: kv[1])
            rows.append((cat, best, k / n, n))
        rows.sort(key=lambda r: (-r[2], -r[3], r[0]))
        return rows[:top]


@dataclass(frozen=True)
class Figure:
    """One row of the realism table.

    Attributes
    ----------
    key : str
        Stable name in the JSON, e.g. ``"room_type_tvd"``.
    group : str
        ``"layout"``, ``"calibration"`` or ``"furniture"``.
    label : str
        What it measures, in words.
    value : float or None
        The measured figure; None when the scenes lack the records it needs ("n/a").
    op : str
        How it meets its target: ``">="``, ``"<="``, ``"=="`` or ``"+-"`` (within `tolerance` of it).
    target : float
        The bound (or the reference value for ``"+-"``).
    tolerance : float
        For ``"+-"``: the allowed distance from `target`.
    unit : str
        ``"share"`` (printed as a percentage), ``"count"`` or ``"ratio"``.
    detail : str
        Counts behind the figure (``"41 of 120 floors"``).
    """

    key: str
    group: str
    label: str
    value: float | None
    op: str
    target: float
    tolerance: float = 0.0
    unit: str = "share"
    detail: str = ""

    @property
    def passed(self) -> bool | None:
        if self.value is None:
            return None
        v, t = self.value, self.target
        return bool({">=": v >= t - 1e-12, "<=": v <= t + 1e-12, "==": abs(v - t) <= 1e-12,
                     "+-": abs(v - t) <= self.tolerance + 1e-12}[self.op])

    def to_dict(self) -> dict:
        value = None if self.value is None else float(self.value)
        return {"key": self.key, "group": self.group, "label": self.label, "value": value, "op": self.op,
                "target": self.target, "tolerance": self.tolerance, "unit": self.unit, "detail": self.detail,
                "pass": self.passed}


def total_variation(p: dict[str, float], q: dict[str, float]) -> float:
    """Total variation distance of two distributions over names: half the L1 distance."""
    # Summed in sorted order: a set's order follows the string hash seed, and float sums in another
    # order differ in their last digits (the realism JSON differed between identical runs).
    return 0.5 * sum(abs(p.get(k, 0.0) - q.get(k, 0.0)) for k in sorted(set(p) | set(q)))


def top_object_rooms(stats: SceneStats, ref: Reference, n: int = 12) -> list[tuple[str, str | None, frozenset[str]]]:
    """For the reference's `n` most widespread objects: (class, generated top room type, reference top types)."""
    rows = []
    for cat in ref.top_objects(n):
        by_type = stats.rooms_with.get(cat)
        mine = max(sorted(by_type.items()), key=lambda kv: kv[1])[0] if by_type else None
        rows.append((cat, mine, ref.top_rooms(cat)))
    return rows


def realism(stats: SceneStats, ref: Reference | None = None) -> list[Figure]:
    """The realism figures (layout, calibration, furniture, failed specs), each beside its target."""
    ref = ref or reference()
    rooms = len(stats.counted_per_room)

    def share(k: int, n: int, ok: bool = True) -> float | None:
        return k / n if ok and n else None

    stars = stats.floors_star_eligible
    top = top_object_rooms(stats, ref)
    hits = sum(mine in want for _, mine, want in top)
    empty = sum(c == 0 for c in stats.counted_per_room)
    full = sum(c >= FULL_ROOM for c in stats.counted_per_room)
    door_kinds = stats.have_door_kinds
    attempted = stats.scenes + len(stats.failed)
    return [
        Figure("failed_seeds", "generation", "specs that failed to generate", float(len(stats.failed)), "==", 0.0,
               unit="count", detail=", ".join(f"seed {seed}: {msg}" for seed, msg in stats.failed[:3])
               or f"all {attempted} generated"),
        Figure("floors_non_rectangular", "layout", "floor outlines not rectangular",
               share(stats.floors_non_rect, stats.floors_with_outline), ">=", 0.40,
               detail=f"{stats.floors_non_rect} of {stats.floors_with_outline} floors"),
        Figure("rooms_non_rectangular", "layout", "rooms not rectangular", share(stats.rooms_non_rect, rooms),
               ">=", 0.15, detail=f"{stats.rooms_non_rect} of {rooms} rooms"),
        Figure("floors_with_loop", "layout", "floors whose door graph has a loop",
               share(stats.floors_loop, stats.floor_count), ">=", 0.30,
               detail=f"{stats.floors_loop} of {stats.floor_count} floors"),
        Figure("floors_pure_star", "layout", "pure stars (floors of 3+ rooms)", share(stats.floors_star, stars),
               "<=", 0.30, detail=f"{stats.floors_star} of {stars} floors"),
        Figure("distinct_floor_shapes", "layout", "distinct floor shapes per 100 floors",
               share(100 * len(stats.shapes), stats.floor_count), ">=", 60.0, unit="count",
               detail=f"{len(stats.shapes)} classes in {stats.floor_count} floors"),
        Figure("bathrooms_ensuite", "layout", "bathrooms en-suite", share(stats.ensuite, stats.bathrooms),
               ">=", 0.25, detail=f"{stats.ensuite} of {stats.bathrooms} bathrooms"),
        Figure("open_plan", "layout", "dwellings with kitchen + living room: open plan",
               share(stats.open_plan, stats.kitchen_living, door_kinds), ">=", 0.30,
               detail=f"{stats.open_plan} of {stats.kitchen_living} dwellings" if door_kinds else "no door kinds"),
        Figure("ground_floor_entrance", "layout", "ground floors with an entrance",
               share(stats.ground_with_entrance, stats.ground_floors, door_kinds), "==", 1.0,
               detail=f"{stats.ground_with_entrance} of {stats.ground_floors} ground floors"
               if door_kinds else "no door kinds"),
        Figure("exterior_rooms_with_window", "layout", "rooms with an exterior wall that have a window",
               share(stats.exterior_with_window, stats.exterior_rooms, stats.have_windows), ">=", 0.80,
               detail=f"{stats.exterior_with_window} of {stats.exterior_rooms} rooms"
               if stats.have_windows else "no windows or floor outlines"),
        Figure("room_aspect_median", "layout", f"room aspect ratio median (reference {ref.aspect_median:g})",
               float(np.median(stats.aspects)) if stats.aspects else None, "<=", 1.6, unit="ratio"),
        Figure("room_type_tvd", "calibration", "room-type total variation distance to the reference",
               total_variation(stats.room_type_shares(), ref.room_type_shares) if rooms else None, "<=", 0.10,
               unit="ratio"),
        Figure("empty_rooms", "calibration", "rooms with no object (reference classes)", share(empty, rooms),
               "+-", ref.empty_share, 0.05, detail=f"{empty} of {rooms} rooms"),
        Figure("full_rooms", "calibration", f"rooms with {FULL_ROOM}+ objects (reference classes)",
               share(full, rooms), "+-", ref.full_share, 0.05, detail=f"{full} of {rooms} rooms"),
        Figure("top_object_rooms", "calibration", f"top {len(top)} objects in the reference's room type",
               float(hits) if rooms else None, ">=", 10.0, unit="count",
               detail=", ".join(f"{c}: {m or '-'}" for c, m, w in top if m not in w) or "all"),
        Figure("dining_chairs_off", "furniture", "dining chairs not facing their table",
               float(stats.dining_chairs_off) if rooms else None, "==", 0.0, unit="count",
               detail=f"of {stats.dining_chairs} dining chairs"),
        Figure("tvs_off", "furniture", "TVs not facing the couch", float(stats.tvs_off) if rooms else None,
               "==", 0.0, unit="count", detail=f"of {stats.tvs_with_couch} TVs in rooms with a couch"),
        Figure("beds_off_wall", "furniture", "beds not touching a wall", float(stats.beds_off_wall) if rooms else None,
               "==", 0.0, unit="count", detail=f"of {stats.beds} beds"),
    ]


def collect(scenes: Iterable[Scene]) -> SceneStats:
    stats = SceneStats()
    for s in scenes:
        stats.add(s)
    return stats


def gather(specs: Sequence[ApartmentSpec], jobs: int = 1,
           progress: Callable[[int, int], None] | None = None) -> SceneStats:
    """Generate every spec (unverified: statistics only) and collect its counts, on `jobs` processes.

    Merged in the order of `specs`, so the result does not depend on `jobs`.
    """
    stats = SceneStats()
    if jobs == 1:
        parts = map(_one, specs)
        return _merge_all(stats, parts, len(specs), progress)
    with ProcessPoolExecutor(jobs) as pool:
        return _merge_all(stats, pool.map(_one, specs, chunksize=4), len(specs), progress)


def _one(spec: ApartmentSpec) -> SceneStats:
    try:
        return collect([generate(spec, check=False)])
    except ScenesError as e:  # a seed the generator cannot build is a finding of the table, not its end
        return SceneStats(failed=[(spec.seed, str(e))])


def _merge_all(stats: SceneStats, parts: Iterable[SceneStats], n: int,
               progress: Callable[[int, int], None] | None) -> SceneStats:
    for k, part in enumerate(parts, 1):
        stats.merge(part)
        if progress is not None:
            progress(k, n)
    return stats


def format_realism(figures: list[Figure]) -> str:
    """The realism table: figure, value, target, pass/fail."""
    lines = [f"{'figure':<52} {'value':>8} {'target':>14}  {'':4}  detail"]
    group = None
    for f in figures:
        if f.group != group:
            group = f.group
            lines.append(f"-- {group}")
        lines.append(f"{f.label:<52} {_fmt(f.value, f.unit):>8} {_target(f):>14}  "
                     f"{ {True: 'pass', False: 'FAIL', None: 'n/a'}[f.passed]:4}  {f.detail}")
    return "\n".join(lines)


def realism_json(stats: SceneStats, figures: list[Figure], ref: Reference | None = None) -> dict:
    """The table and the distributions behind it, ready for json.dump."""
    ref = ref or reference()
    mine = stats.room_type_shares()
    return {
        "schema": "simharness.realism/1",
        "reference": ref.source,
        "scenes": stats.scenes,
        "rooms": stats.rooms,
        "failed": [{"seed": seed, "error": msg} for seed, msg in stats.failed],
        "floors_per_building": {str(k): v for k, v in sorted(stats.floors.items())},
        "rooms_per_building_mean": float(np.mean(stats.room_counts)) if stats.room_counts else None,
        "figures": [f.to_dict() for f in figures],
        "room_type_shares": {t: {"generated": round(mine.get(t, 0.0), 4), "reference": ref.room_type_shares.get(t, 0.0)}
                             for t in sorted(set(mine) | set(ref.room_type_shares))},
        "top_object_rooms": [{"object": c, "generated": m, "reference": sorted(w), "match": m in w}
                             for c, m, w in top_object_rooms(stats, ref)],
    }


def format_stats(stats: SceneStats, ref: Reference | None = None) -> str:
    """Plain-text tables of the statistics, against the reference."""
    ref = ref or reference()
    counted = stats.counted_per_room
    lines = [f"{stats.scenes} apartments, {stats.rooms} rooms, {sum(stats.categories.values())} objects, "
             f"{len(stats.categories)} object categories; floors: "
             + ", ".join(f"{k}: {v}" for k, v in sorted(stats.floors.items())),
             f"multi-functional rooms: {stats.multifunctional} ({stats.multifunctional / max(stats.rooms, 1):.1%})",
             f"objects per room (corridors, staircases, closets excluded): mean {stats.furnished_mean:.2f}, "
             f"median {stats.furnished_median:.1f}",
             f"reference-class objects per room: mean {np.mean(counted) if counted else 0:.2f} "
             f"(reference {ref.objects_per_room:g})", "",
             f"{'room type':<16} {'rooms':>6} {'share':>7} {'reference':>9} {'objects/room':>13} {'min':>4} {'max':>4}"]
    shares = stats.room_type_shares()
    for t in sorted(set(stats.room_types) | set(ref.room_type_shares), key=lambda t: (-stats.room_types[t], t)):
        ns = stats.objects_per_room.get(t) or [0]
        lines.append(f"{t:<16} {stats.room_types[t]:>6} {shares.get(t, 0):>7.1%} "
                     f"{ref.room_type_shares.get(t, 0):>9.1%} {np.mean(ns):>13.2f} {min(ns):>4} {max(ns):>4}")
    lines += ["", f"{'object':<16} {'most likely room':<16} {'P(room|object)':>14}  {'reference':<24} {'rooms':>6} "
              f"{'ref rooms':>9}"]
    for cat in ref.top_objects(len(ref.rooms_with)):
        got = stats.object_rooms(cat)
        mine = max(sorted(got.items()), key=lambda kv: kv[1]) if got else ("-", 0.0)
        want = ref.room_given_object[cat]
        best = max(want, key=want.get)
        lines.append(f"{cat:<16} {mine[0]:<16} {mine[1]:>14.2f}  {best + f' {want[best]:.2f}':<24} "
                     f"{sum(stats.rooms_with.get(cat, Counter()).values()):>6} {ref.rooms_with[cat]:>9}")
    lines += ["", "object categories: " + ", ".join(f"{c} {n}" for c, n in sorted(stats.categories.items()))]
    return "\n".join(lines)


def _add_shape(shapes: list[nx.Graph], g: nx.Graph) -> None:
    plain = nx.convert_node_labels_to_integers(g)
    if not any(nx.faster_could_be_isomorphic(plain, h) and nx.is_isomorphic(plain, h) for h in shapes):
        shapes.append(plain)


def _non_rectangular(polygon) -> bool:
    p = np.asarray(polygon, float)
    bbox = (p[:, 0].max() - p[:, 0].min()) * (p[:, 1].max() - p[:, 1].min())
    return bbox > 0 and abs(bbox - Polygon(p).area) > 0.01 * bbox


def _exterior(polygon, ring) -> bool:
    p = list(polygon)
    return any(LineString([a, b]).intersection(ring).length >= EXTERIOR_EDGE_MIN for a, b in zip(p, p[1:] + p[:1]))


def _other(pair: tuple[str, str], me: str) -> str:
    return pair[1] if pair[0] == me else pair[0]


def _open_plan_pair(a: str | None, b: str | None) -> bool:
    return (a in OPEN_PLAN_AREAS and b in OPEN_PLAN_AREAS | HALLS) or (b in OPEN_PLAN_AREAS and a in HALLS)


def _xy(o) -> np.ndarray:
    return np.asarray(o.T_world_object[:2, 3], float)


def _point(o) -> Point:
    return Point(*_xy(o))


def _footprint(o) -> Polygon:
    (x0, y0, _), (x1, y1, _) = o.aabb
    return box(x0, y0, x1, y1)


def _faces(o, target) -> bool:
    """Whether `o`'s front (+y of its frame) points at `target`'s centre within the tolerance."""
    front = np.asarray(o.T_world_object[:2, 1], float)
    to = _xy(target) - _xy(o)
    if np.linalg.norm(to) < 1e-9 or np.linalg.norm(front) < 1e-9:
        return False
    cos = float(front @ to / (np.linalg.norm(front) * np.linalg.norm(to)))
    return cos >= math.cos(math.radians(FACING_TOLERANCE_DEG))


def _back_edge(o) -> LineString:
    """The back edge (-y side) of an object's footprint, world frame."""
    T = o.T_world_object
    c, ex, ey = T[:2, 3], T[:2, 0], T[:2, 1]
    hw, hd = o.extents[0] / 2, o.extents[1] / 2
    back = c - ey * hd
    return LineString([back - ex * hw, back + ex * hw])


def _fmt(v: float | None, unit: str) -> str:
    if v is None:
        return "n/a"
    return f"{v:.1%}" if unit == "share" else f"{v:.0f}" if unit == "count" else f"{v:.3f}"


def _target(f: Figure) -> str:
    t = _fmt(f.target, f.unit)
    return f"{t} +- {f.tolerance * 100:.0f} pts" if f.op == "+-" else f"{f.op} {t}"
