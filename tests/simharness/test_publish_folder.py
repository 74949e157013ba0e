"""simharness's one publisher of whole folders (`simharness.outdir.publish_folder`)."""

from simharness.outdir import publish_folder


def _folder(path, text):
    path.mkdir()
    (path / "a.txt").write_text(text)
    return path


def test_a_folder_is_moved_into_an_absent_or_empty_place(tmp_path):
    assert publish_folder(_folder(tmp_path / ".new", "1"), tmp_path / "item")
    (tmp_path / "empty").mkdir()
    assert publish_folder(_folder(tmp_path / ".new2", "2"), tmp_path / "empty")
    assert (tmp_path / "item" / "a.txt").read_text() == "1" and (tmp_path / "empty" / "a.txt").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "item"]


def test_an_earlier_attempt_is_replaced_whole(tmp_path):
    old = _folder(tmp_path / "item", "old")
    (old / "stale.txt").write_text("from a failed attempt")
    assert publish_folder(_folder(tmp_path / ".new", "new"), tmp_path / "item")
    assert sorted(p.name for p in (tmp_path / "item").iterdir()) == ["a.txt"]
    assert (tmp_path / "item" / "a.txt").read_text() == "new" and not (tmp_path / ".new").exists()


def test_another_writers_finished_result_is_kept(tmp_path):
    _folder(tmp_path / "item", "theirs")
    done = lambda folder: (folder / "a.txt").exists()  # noqa: E731
    assert publish_folder(_folder(tmp_path / ".mine", "mine"), tmp_path / "item", keep=done) is False
    assert (tmp_path / "item" / "a.txt").read_text() == "theirs" and not (tmp_path / ".mine").exists()
    # What `keep` does not call finished is replaced.
    assert publish_folder(_folder(tmp_path / ".mine", "mine"), tmp_path / "item", keep=lambda f: False)
    assert (tmp_path / "item" / "a.txt").read_text() == "mine"
