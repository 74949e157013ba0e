"""Statistics over many generated apartments: how real homes they resemble.

The numbers to compare with the Stanford 3D Scene Graph data: rooms hold 3.2 objects on average
(median 2), corridors, closets and staircases are nearly empty, some rooms are multi-functional.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from scenes.model import Scene

SPARSE_TYPES = ("corridor", "staircase", "closet")  # left out of the furnished-room mean


@dataclass
class SceneStats:
    """Counts gathered from scenes; derived numbers are properties."""

    scenes: int = 0
    room_types: Counter = field(default_factory=Counter)
    objects_per_room: dict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    categories: Counter = field(default_factory=Counter)
    rooms_with: dict[str, Counter] = field(default_factory=lambda: defaultdict(Counter))  # category -> type -> rooms
    multifunctional: int = 0
    floors: Counter = field(default_factory=Counter)

    def add(self, scene: Scene) -> None:
        self.scenes += 1
        self.floors[len(scene.floors)] += 1
        per_room = Counter(o.room for o in scene.objects)
        cats_in = defaultdict(set)
        for o in scene.objects:
            self.categories[o.category] += 1
            cats_in[o.room].add(o.category)
        for r in scene.rooms:
            self.room_types[r.label] += 1
            self.objects_per_room[r.label].append(per_room[r.id])
            self.multifunctional += r.multifunctional
            for c in cats_in[r.id]:
                self.rooms_with[c][r.label] += 1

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


def collect(scenes: Iterable[Scene]) -> SceneStats:
    stats = SceneStats()
    for s in scenes:
        stats.add(s)
    return stats


def format_stats(stats: SceneStats) -> str:
    """Plain-text tables of the statistics."""
    lines = [f"{stats.scenes} apartments, {stats.rooms} rooms, {sum(stats.categories.values())} objects, "
             f"{len(stats.categories)} object categories; floors: "
             + ", ".join(f"{k}: {v}" for k, v in sorted(stats.floors.items())),
             f"multi-functional rooms: {stats.multifunctional} ({stats.multifunctional / max(stats.rooms, 1):.1%})",
             f"objects per room (corridors, staircases, closets excluded): mean {stats.furnished_mean:.2f}, "
             f"median {stats.furnished_median:.1f}", "",
             f"{'room type':<16} {'rooms':>6} {'share':>7} {'objects/room':>13} {'min':>4} {'max':>4}"]
    for t, n in sorted(stats.room_types.items(), key=lambda kv: (-kv[1], kv[0])):
        ns = stats.objects_per_room[t]
        lines.append(f"{t:<16} {n:>6} {n / stats.rooms:>7.1%} {np.mean(ns):>13.2f} {min(ns):>4} {max(ns):>4}")
    lines += ["", f"{'object':<16} {'most likely room':<16} {'P(room|object)':>14} {'rooms':>6}"]
    for cat, t, p, n in stats.indicative():
        lines.append(f"{cat:<16} {t:<16} {p:>14.2f} {n:>6}")
    lines += ["", "object categories: " + ", ".join(f"{c} {n}" for c, n in sorted(stats.categories.items()))]
    return "\n".join(lines)
