from scenes.stats import collect, format_stats


def test_stats_count_rooms_and_objects(two_floor):
    stats = collect([two_floor, two_floor])
    assert stats.scenes == 2
    assert stats.rooms == 2 * len(two_floor.rooms)
    assert sum(stats.categories.values()) == 2 * len(two_floor.objects)
    assert stats.room_types["staircase"] == 4
    text = format_stats(stats)
    assert "room type" in text and "P(room|object)" in text and "staircase" in text


def test_indicative_objects_point_to_their_rooms(scenes_1_50):
    rows = {cat: (room, p) for cat, room, p, n in collect(scenes_1_50).indicative(top=60)}
    assert rows["toilet"][0] == "bathroom" and rows["toilet"][1] > 0.9
    assert rows["refrigerator"][0] == "kitchen"
    assert rows["bed"][0] in ("bedroom", "childs_room")
