"""`generate --stats`: the realism table of scenes.stats, written and checked through the CLI."""

import json

import pytest

from simharness.cli import main


def test_cli_writes_the_realism_table(tmp_path, capsys):
    out = tmp_path / "realism.json"
    assert main(["generate", "--stats", "--seeds", "1-3", "--preset", "small", "--stats-json", str(out)]) == 0
    text = capsys.readouterr()
    assert "room-type total variation distance" in text.out and "generated 3/3 apartments" in text.err
    data = json.loads(out.read_text())
    assert data["scenes"] == 3 and data["floors_per_building"] == {"1": 3}
    assert len(data["figures"]) == 18 and data["failed"] == []


@pytest.mark.parametrize("argv, text", [
    (["--jobs", "0"], "--jobs = 0: must be an integer in [1, 256]"),
    (["--jobs", "100000"], "--jobs = 100000: must be an integer in [1, 256]"),
    (["--seeds", "1-999999999999"], "--seeds '1-999999999999': more than 100000 seeds"),
    (["--stats-json", "/no/such/folder/r.json"], "folder /no/such/folder does not exist"),
])
def test_cli_stats_rejects_bad_options(argv, text, capsys):
    assert main(["generate", "--stats", "--seeds", "1"] + argv) == 2
    assert text in capsys.readouterr().err


def test_stats_json_needs_stats(capsys):
    assert main(["generate", "--seed", "1", "--stats-json", "x.json"]) == 2
    assert "--stats-json goes with --stats" in capsys.readouterr().err
