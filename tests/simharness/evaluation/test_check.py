"""Regression check of metrics.json against a baseline: statuses, tolerances, the table and file errors."""

import copy
import json
import re

import pytest

from simharness.evaluation.check import (CHECKED, DEFAULT_TOLERANCES, CheckConfig, check, config_from_tolerances,
                              load_metrics, parse_tolerance)
from simharness.errors import UsageError


def _metrics() -> dict:
    """A complete metrics.json with every section scored."""
    return {
        "schema": "simharness.metrics/1",
        "config": {"match_radius": 0.3},
        "objects": {"precision": 0.9, "recall": 0.8, "f1": 0.847, "label_accuracy": 0.95, "split_rate": 0.05,
                    "pointcloud_mean_error": 0.010, "nodes": 40, "ground_truth": 45, "matched": 36, "splits": 2},
        "mesh": {"accuracy": 0.97, "completeness": 0.88, "vertices": 120000},
        "places": {"in_free_space": 0.99, "connected_per_floor": True, "places": 300, "min_clearance": 0.3},
        "rooms": {"precision": 0.9, "recall": 0.8, "f1": 0.847, "predicted": 11, "ground_truth": 12,
                  "count_error": -1, "label_accuracy": 0.75, "label_coverage": 0.9, "direct_label_accuracy": 0.6,
                  "direct_label_coverage": 0.9, "object_parent_accuracy": 0.85,
                  "per_room": [{"id": "room_0", "label": "kitchen"}]},
        "floors": {"predicted": 2, "ground_truth": 2, "accuracy": 1.0, "room_floor_accuracy": 0.95,
                   "elevation_error": 0.02},
        "queries": {"success": 0.8, "success_gt": 0.9},
        "tasks": {"success": 0.5, "spl": 0.4, "success_oracle": 0.95},
    }


def _with(doc: dict, **values) -> dict:
    """A copy of `doc` with dotted keys (written with __ for the dot) set to new values."""
    doc = copy.deepcopy(doc)
    for dotted, value in values.items():
        section, name = dotted.split("__")
        doc[section][name] = value
    return doc


def _status(result, key):
    return next(c for c in result.checks if c.key == key).status


def _keys(checks):
    return [c.key for c in checks]


def test_identical_metrics_pass():
    result = check(_metrics(), _metrics())
    assert result.ok and result.regressed == []
    assert _keys(result.checks) == list(CHECKED)
    assert {c.status for c in result.checks} == {"ok"}
    assert result.summary() == f"ok: {len(CHECKED)} metrics within tolerance of the baseline"


def test_degraded_rooms_precision_is_named():
    result = check(_with(_metrics(), rooms__precision=0.85), _metrics())
    assert not result.ok
    assert _keys(result.regressed) == ["rooms.precision"]
    bad = result.regressed[0]
    assert (bad.baseline, bad.current, bad.tolerance, bad.direction) == (0.9, 0.85, 0.02, "higher")
    assert bad.delta == pytest.approx(-0.05)
    assert result.summary() == f"FAILED: 1 of {len(CHECKED)} metrics regressed: rooms.precision"


def test_within_tolerance_passes_and_the_edge_is_inclusive():
    assert check(_with(_metrics(), rooms__precision=0.885), _metrics()).ok
    # 0.80 - 0.02 is not exactly 0.78 in floats: the epsilon lets the edge pass ...
    assert check(_with(_metrics(), rooms__recall=0.78), _metrics()).ok
    # ... and only the edge.
    assert _keys(check(_with(_metrics(), rooms__recall=0.7799), _metrics()).regressed) == ["rooms.recall"]


def test_improvements_are_improved_and_pass():
    result = check(_with(_metrics(), rooms__precision=0.95, objects__pointcloud_mean_error=0.004), _metrics())
    assert result.ok
    assert _status(result, "rooms.precision") == "improved"
    assert _status(result, "objects.pointcloud_mean_error") == "improved"
    # A gain within the tolerance is noise, not an improvement.
    assert _status(check(_with(_metrics(), rooms__precision=0.91), _metrics()), "rooms.precision") == "ok"


def test_lower_is_better_metrics_regress_when_they_rise():
    result = check(_with(_metrics(), objects__pointcloud_mean_error=0.016, objects__split_rate=0.1), _metrics())
    assert _keys(result.regressed) == ["objects.split_rate", "objects.pointcloud_mean_error"]
    pc = result.regressed[1]
    assert (pc.direction, pc.tolerance) == ("lower", 0.005)
    assert pc.delta == pytest.approx(0.006)
    # Within the 5 mm default, and a fall, both pass.
    assert check(_with(_metrics(), objects__pointcloud_mean_error=0.014), _metrics()).ok
    assert check(_with(_metrics(), floors__elevation_error=0.06), _metrics()).ok
    assert _keys(check(_with(_metrics(), floors__elevation_error=0.08), _metrics()).regressed) == [
        "floors.elevation_error"]


def test_count_error_is_judged_by_absolute_value():
    grown = check(_with(_metrics(), rooms__count_error=2), _with(_metrics(), rooms__count_error=-1))
    assert _keys(grown.regressed) == ["rooms.count_error"]
    c = grown.regressed[0]
    assert (c.baseline, c.current, c.delta, c.tolerance, c.direction) == (-1, 2, 1, 0, "abs_lower")
    flipped = check(_with(_metrics(), rooms__count_error=-2), _with(_metrics(), rooms__count_error=2))
    assert flipped.ok and _status(flipped, "rooms.count_error") == "ok"
    shrunk = check(_with(_metrics(), rooms__count_error=1), _with(_metrics(), rooms__count_error=-3))
    assert _status(shrunk, "rooms.count_error") == "improved"
    # A tolerance of one room lets it drift by one.
    assert check(_with(_metrics(), rooms__count_error=2), _with(_metrics(), rooms__count_error=-1),
                 CheckConfig(tolerances=(("rooms.count_error", 1),))).ok


def test_connected_per_floor_must_stay_true():
    broken = check(_with(_metrics(), places__connected_per_floor=False), _metrics())
    assert _keys(broken.regressed) == ["places.connected_per_floor"]
    c = broken.regressed[0]
    assert (c.baseline, c.current, c.delta, c.tolerance, c.direction) == (True, False, None, None, "stays_true")
    false = _with(_metrics(), places__connected_per_floor=False)
    assert _status(check(_metrics(), false), "places.connected_per_floor") == "improved"
    assert _status(check(false, false), "places.connected_per_floor") == "ok"
    # A global tolerance does not soften a boolean.
    assert not check(false, _metrics(), CheckConfig(tolerance=1.0)).ok


def test_metric_missing_from_current_regresses():
    current = _metrics()
    del current["objects"]["recall"]
    current["mesh"]["completeness"] = None
    result = check(current, _metrics())
    assert _keys(result.regressed) == ["objects.recall", "mesh.completeness"]
    assert {c.status for c in result.regressed} == {"missing"}
    assert result.regressed[0].current is None and result.regressed[0].delta is None
    # A whole section no longer scored: each of its checked metrics is missing.
    result = check(_with(_metrics()) | {"floors": None}, _metrics())
    assert _keys(result.regressed) == ["floors.accuracy", "floors.room_floor_accuracy", "floors.elevation_error"]
    no_rooms = _metrics()
    del no_rooms["rooms"]
    assert _keys(check(no_rooms, _metrics()).regressed) == [k for k in CHECKED if k.startswith("rooms.")]


@pytest.mark.parametrize("side", ["metrics", "baseline"])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_value_that_is_not_finite_is_a_damaged_file(side, value):
    # NaN compares false with everything: once it counted as "no value", and a NaN in the baseline
    # made the metric "new", which passes, so a damaged baseline silently stopped guarding it.
    damaged = _with(_metrics(), mesh__accuracy=value)
    args = (damaged, _metrics()) if side == "metrics" else (_metrics(), damaged)
    with pytest.raises(UsageError, match=rf"{side} mesh.accuracy = {value!r}: not a finite number"):
        check(*args)


def test_a_baseline_that_cannot_guard_a_metric_is_refused():
    gone = _metrics()
    del gone["rooms"]["recall"]
    null = _with(_metrics(), objects__pointcloud_mean_error=None)
    for baseline, named in ((gone, "rooms.recall (absent from its section, now 0.8)"),
                            (null, "objects.pointcloud_mean_error (null, now 0.01)")):
        with pytest.raises(UsageError, match=re.escape(named)) as e:
            check(_metrics(), baseline)
        assert "regenerate it" in str(e.value)
    # Terrible values cannot pass through a damaged baseline either.
    with pytest.raises(UsageError, match="pointcloud_mean_error"):
        check(_with(_metrics(), objects__pointcloud_mean_error=9.0), null)


def test_a_layer_the_baseline_never_scored_is_new():
    baseline = _metrics() | {"floors": None}
    del baseline["rooms"]
    result = check(_metrics(), baseline)
    assert result.ok
    assert [c.status for c in result.checks if c.key.startswith(("rooms.", "floors."))] == ["new"] * 11
    both_null = _with(_metrics(), mesh__completeness=None)
    assert _status(check(both_null, both_null), "mesh.completeness") == "skipped"


def test_global_tolerance_overrides_the_defaults():
    worse = _with(_metrics(), rooms__precision=0.85, objects__pointcloud_mean_error=0.05)
    assert _keys(check(worse, _metrics()).regressed) == ["objects.pointcloud_mean_error", "rooms.precision"]
    loose = CheckConfig(tolerance=0.1)
    assert check(worse, _metrics(), loose).ok
    assert {c.tolerance for c in check(worse, _metrics(), loose).checks} == {0.1, None}
    tight = CheckConfig(tolerance=0.0)
    assert _keys(check(_with(_metrics(), rooms__precision=0.899), _metrics(), tight).regressed) == [
        "rooms.precision"]


def test_per_key_tolerance_overrides_default_and_global():
    worse = _with(_metrics(), rooms__precision=0.85, rooms__recall=0.75)
    config = CheckConfig(tolerances=(("rooms.precision", 0.1),))
    assert _keys(check(worse, _metrics(), config).regressed) == ["rooms.recall"]
    assert config.tolerance_of("rooms.precision") == 0.1
    assert config.tolerance_of("rooms.recall") == DEFAULT_TOLERANCES["rooms.recall"] == 0.02
    # The per-key value wins over the global one, and a later pair over an earlier one.
    config = CheckConfig(tolerance=0.1, tolerances=(("rooms.precision", 0.5), ("rooms.precision", 0.0)))
    assert _keys(check(worse, _metrics(), config).regressed) == ["rooms.precision"]


def test_bad_tolerances_raise_naming_the_value():
    with pytest.raises(UsageError, match=r"'rooms\.precison' is not a checked metric\. "
                                         r"Did you mean 'rooms\.precision'\? Checked: objects\.precision"):
        CheckConfig(tolerances=(("rooms.precison", 0.1),))
    with pytest.raises(UsageError, match=r"places\.connected_per_floor is true or false, so it takes no tolerance"):
        CheckConfig(tolerances=(("places.connected_per_floor", 0.1),))
    with pytest.raises(UsageError, match=r"tolerance = -0\.1: must be a finite number >= 0"):
        CheckConfig(tolerance=-0.1)
    with pytest.raises(UsageError, match=r"tolerance of rooms\.f1 = inf"):
        CheckConfig(tolerances=(("rooms.f1", float("inf")),))
    with pytest.raises(UsageError, match=r"tolerances entry 'rooms\.f1': must be a \(metric, tolerance\) pair"):
        CheckConfig(tolerances=("rooms.f1",))
    assert CheckConfig(tolerance=0.0, tolerances=(("rooms.f1", 0),)).tolerance_of("rooms.f1") == 0


def test_parse_tolerance_forms():
    assert parse_tolerance("0.05") == 0.05
    assert parse_tolerance("rooms.precision=0.05") == ("rooms.precision", 0.05)
    assert parse_tolerance(" rooms.count_error = 1 ") == ("rooms.count_error", 1.0)
    config = config_from_tolerances(["0.1", "rooms.precision=0.05", "0.2"])
    assert config == CheckConfig(tolerance=0.2, tolerances=(("rooms.precision", 0.05),))
    assert config_from_tolerances([]) == CheckConfig()


@pytest.mark.parametrize("text, message", [
    ("abc", (r"tolerance 'abc': give one tolerance for every metric \(e\.g\. 0\.05\) or METRIC=TOLERANCE "
             r"\(e\.g\. rooms\.precision=0\.05\)")),
    ("rooms.precision=", r"tolerance 'rooms\.precision=': give .* METRIC=TOLERANCE"),
    ("rooms.precision=high", r"tolerance 'rooms\.precision=high': give .* METRIC=TOLERANCE"),
    ("=0.1", r"tolerance '=0\.1' names no metric: give .* METRIC=TOLERANCE"),
    ("-0.1", r"tolerance = -0\.1: must be a finite number >= 0"),
    ("nan", r"tolerance = nan: must be a finite number >= 0"),
    ("room.precision=0.1", r"'room\.precision' is not a checked metric\. Did you mean 'rooms\.precision'\?"),
])
def test_parse_tolerance_rejects_bad_text(text, message):
    with pytest.raises(UsageError, match=message):
        parse_tolerance(text)


def test_wrong_value_types_raise_naming_the_key():
    with pytest.raises(UsageError, match=r"baseline rooms\.precision = 'high': must be a number or null"):
        check(_metrics(), _with(_metrics(), rooms__precision="high"))
    with pytest.raises(UsageError, match=r"metrics places\.connected_per_floor = 1: must be true, false or null"):
        check(_with(_metrics(), places__connected_per_floor=1), _metrics())
    with pytest.raises(UsageError, match=r"metrics objects\.recall = True: must be a number or null"):
        check(_with(_metrics(), objects__recall=True), _metrics())
    with pytest.raises(UsageError, match=r"metrics section 'mesh' is list \[\]: must be an object or null"):
        check(_metrics() | {"mesh": []}, _metrics())


def test_format_table_lists_every_metric_aligned():
    current = _with(_metrics(), rooms__precision=0.85, places__connected_per_floor=False, mesh__completeness=None)
    baseline = _with(_metrics(), mesh__completeness=None)
    lines = check(current, baseline).format_table().splitlines()
    assert lines[0].split() == ["metric", "baseline", "current", "delta", "tolerance", "status"]
    assert len(lines) == 1 + len(CHECKED)
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert rows["rooms.precision"] == ["rooms.precision", "0.9000", "0.8500", "-0.0500", "0.0200", "regressed"]
    assert rows["places.connected_per_floor"] == ["places.connected_per_floor", "true", "false", "-", "-",
                                                  "regressed"]
    assert rows["mesh.completeness"] == ["mesh.completeness", "-", "-", "-", "0.0200", "skipped"]
    assert rows["rooms.count_error"] == ["rooms.count_error", "-1", "-1", "+0", "0", "ok"]
    # Numbers are right-aligned under their headers: each column ends where its header ends.
    for header in ("baseline", "current", "delta", "tolerance"):
        end = lines[0].index(header) + len(header)
        assert all(line[end - 1] != " " and line[end] == " " for line in lines[1:]), header


def test_to_dict_and_write_json(tmp_path):
    result = check(_with(_metrics(), rooms__precision=0.85), _metrics())
    doc = json.loads(json.dumps(result.to_dict()))
    assert (doc["schema"], doc["ok"], doc["regressed"]) == ("simharness.evaluation.check/1", False, ["rooms.precision"])
    row = next(c for c in doc["checks"] if c["key"] == "rooms.precision")
    assert set(row) == {"key", "direction", "baseline", "current", "delta", "tolerance", "status"}
    assert row["status"] == "regressed"
    result.write_json(tmp_path / "check.json")
    assert json.loads((tmp_path / "check.json").read_text()) == doc


def test_load_metrics(tmp_path):
    good = tmp_path / "metrics.json"
    good.write_text(json.dumps(_metrics()))
    assert load_metrics(good) == _metrics()
    with pytest.raises(UsageError, match=re.escape(f"no metrics file at {tmp_path / 'absent.json'}")):
        load_metrics(tmp_path / "absent.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": ')
    with pytest.raises(UsageError, match=re.escape(f"{bad} is not JSON: Expecting value")):
        load_metrics(bad)
    graph = tmp_path / "graph.json"
    graph.write_text(json.dumps({"schema": "sg_pipeline.graph/1"}))
    wrong = f"{graph}: schema 'sg_pipeline.graph/1' is not 'simharness.metrics/1'"
    with pytest.raises(UsageError, match=re.escape(wrong)):
        load_metrics(graph)
    unschemed = tmp_path / "plain.json"
    unschemed.write_text("{}")
    with pytest.raises(UsageError, match=re.escape(f"{unschemed}: schema None is not 'simharness.metrics/1'")):
        load_metrics(unschemed)
    listed = tmp_path / "list.json"
    listed.write_text("[]")
    with pytest.raises(UsageError, match=re.escape(f"{listed} holds a JSON list, not a metrics object")):
        load_metrics(listed)
    with pytest.raises(UsageError, match=re.escape(f"cannot read metrics file {tmp_path}")):
        load_metrics(tmp_path)
