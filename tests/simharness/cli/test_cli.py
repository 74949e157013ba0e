import json

import pytest

from simharness.cli import field_help, main, parse_seeds
from scenes.spec import ApartmentSpec


def test_generate_writes_scene_glb_and_map(tmp_path, capsys):
    assert main(["generate", "--seed", "2", "--floors", "1", "--rooms", "5", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.png", "scene.glb", "scene.json"]
    doc = json.loads((tmp_path / "scene.json").read_text())
    assert doc["seed"] == 2 and len(doc["rooms"]) == 5
    out = capsys.readouterr().out
    assert "seed 2: 1 floor, 5 rooms" in out and f"wrote {tmp_path / 'map.png'}" in out


def test_preset_and_overrides(tmp_path):
    assert main(["generate", "--preset", "tiny", "--seed", "3", "--program", "kitchen,bathroom",
                 "--out", str(tmp_path), "--no-map"]) == 0
    doc = json.loads((tmp_path / "scene.json").read_text())
    assert sorted(r["label"] for r in doc["rooms"]) == ["bathroom", "kitchen"]
    assert doc["spec"]["clutter"] == 0.3 and not (tmp_path / "map.png").exists()


def test_stats_prints_tables(capsys):
    assert main(["generate", "--stats", "--seeds", "1-3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("3 apartments")
    assert "room type" in out and "P(room|object)" in out


@pytest.mark.parametrize("argv, text", [
    (["generate", "--rooms", "-3"], "spec field 'rooms' = -3: must be in [1,"),
    (["generate", "--program", "kitchen,bedrom"], "Did you mean 'bedroom'?"),
    (["generate", "--footprint", "4x4", "--program", "living_room,kitchen,bedroom"], "spec field 'footprint'"),
    (["generate", "--stats", "--seeds", "5-1"], "runs backwards"),
    (["generate", "--seeds", "1-3"], "--seeds goes with --stats"),
])
def test_bad_input_fails_with_a_clear_error(argv, text, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()  # nothing written before the spec was valid


def test_help_comes_from_the_spec_docstrings():
    helps = field_help(ApartmentSpec)
    assert set(helps) == {"seed", "floors", "rooms", "program", "footprint", "multifunctional_share", "clutter",
                          "floor_height", "slab_thickness", "wall_thickness", "door_width"}
    assert helps["clutter"].startswith("Amount of small optional items")


def test_parse_seeds():
    assert parse_seeds("1-3,7,9-10") == [1, 2, 3, 7, 9, 10]
    with pytest.raises(Exception, match="is not N or N-M"):
        parse_seeds("a-b")


def test_a_build_names_its_segmenter(tmp_path, capsys):
    assert main(["build", str(tmp_path), "--out", str(tmp_path / "g"), "--quiet"]) == 2
    err = capsys.readouterr().err
    # No default: the message names the option and every choice, the oracle as one.
    assert "--segmenter" in err and "gt (oracle: the dataset's ground-truth instance masks" in err
    assert "; detector (" in err and "; onnx:PATH (" in err and "Traceback" not in err
