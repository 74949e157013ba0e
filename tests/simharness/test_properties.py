"""Property-based tests: random corruptions of every input a user hands the commands.

graph.json (to score and export), metrics.json (to check, as the metrics or the baseline),
apartment specs (to generate) and dataset files (to score --dataset) are corrupted at random,
structurally (a value replaced, a key dropped or added, an entry duplicated) or byte-wise
(truncated, overwritten, deleted). Whatever the corruption, the command must either succeed with
a valid result or exit 2 with a one-line message: never a traceback, never another code.

The commands run in-process on tiny inputs made once (a 3-room apartment rendered at 64x48, a
3-frame dataset, its graph with light point-cloud sampling), so 200 examples per input kind stay
fast. Examples are derandomized: the same corruptions every run, as any test here.
"""

import contextlib
import copy
import io
import json
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from PIL import Image

import simharness.cli
from scenes.spec import ApartmentSpec
from simharness.cli import build_parser, main

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

EXAMPLES = 200
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large])
#: Light surface sampling: the scorer's work per example stays small, its code paths the same.
SAMPLING = ["--samples-per-m2", "10"]
#: Keys the format has, so that added keys hit what readers look at, not only noise.
KEYS = ["mesh", "pointcloud", "polygon", "layer", "position", "label", "id", "kind", "nodes", "edges", "graph",
        "schema", "floor_heights", "bbox", "aabb", "clearance", "elevation", "votes", "source", "target", "floor",
        "room", "objects", "rooms", "floors", "mesh", "places", "precision", "recall", "connected_per_floor",
        "scene_sha256", "width", "height", "fx", "depth_scale", "segments", "frames"]

LEAF = st.one_of(st.none(), st.booleans(), st.integers(-10**9, 10**9), st.floats(allow_nan=True, allow_infinity=True),
                 st.text(max_size=6), st.sampled_from(["", "..", "../../etc/passwd", "/etc/passwd", "mesh.ply",
                                                       "objects/O0.ply", "sg_pipeline.graph/1",
                                                       "simharness.metrics/1", "two", "O0", "R0", "F0"]))
VALUE = st.recursive(LEAF, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                   st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=4),
                                                                   inner, max_size=4)),
                     max_leaves=6)


def _containers(doc, path=()):
    """(path, container) of every dict and list inside `doc`, `doc` first."""
    yield path, doc
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        if isinstance(v, (dict, list)):
            yield from _containers(v, path + (k,))


@st.composite
def corrupted_json(draw, doc):
    """`doc` with 1-3 structural corruptions, serialised; or its text damaged byte-wise."""
    doc = copy.deepcopy(doc)
    if draw(st.integers(0, 4)) == 0:
        text = json.dumps(doc).encode()
        how = draw(st.sampled_from(["truncate", "overwrite", "empty", "not utf-8"]))
        if how == "truncate":
            return text[:draw(st.integers(0, len(text) - 1))]
        if how == "overwrite":
            at = draw(st.integers(0, len(text) - 1))
            return text[:at] + draw(st.binary(min_size=1, max_size=4)) + text[at + 4:]
        return b"" if how == "empty" else b"\xff\xfe" + text
    for _ in range(draw(st.integers(1, 3))):
        containers = list(_containers(doc))
        # Shallow containers are as likely as deep ones: the top level holds what readers check first.
        depth = draw(st.integers(0, max(len(p) for p, _ in containers)))
        at = [c for p, c in containers if len(p) == depth] or [doc]
        target = draw(st.sampled_from(at))
        op = draw(st.sampled_from(["replace", "delete", "add", "duplicate"]))
        if isinstance(target, dict):
            keys = sorted(target, key=str)
            if op == "add" or not keys:
                target[draw(st.sampled_from(KEYS))] = draw(VALUE)
            elif op == "delete":
                del target[draw(st.sampled_from(keys))]
            else:
                target[draw(st.sampled_from(keys))] = draw(VALUE)
        elif isinstance(target, list):
            if not target or op == "add":
                target.append(draw(VALUE))
            else:
                i = draw(st.integers(0, len(target) - 1))
                if op == "delete":
                    del target[i]
                elif op == "duplicate":
                    target.append(copy.deepcopy(target[i]))
                else:
                    target[i] = draw(VALUE)
        else:
            doc = draw(VALUE)
    return json.dumps(doc).encode()


def command(argv: list[str]) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the CLI in-process; argparse's own exit counts as its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse refuses an option value: usage and exit 2
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def assert_clean(rc: int, out: str, err: str, ok: tuple[int, ...] = (0,)) -> None:
    event(f"exit {rc}")  # the share of valid and refused inputs, in --hypothesis-show-statistics
    assert "Traceback" not in err, err[-3000:]
    assert "Warning" not in err, err[-3000:]  # numpy's overflow and invalid-value warnings among them
    assert rc in ok + (2,), (rc, err[-3000:])
    if rc == 2:
        assert "error:" in err and err.strip(), err[-3000:]


@pytest.fixture(scope="module", autouse=True)
def one_parser():
    """One parser for every command of this module: `main` builds the whole CLI (every command's
    generated options) on each call, which took more of an example's time than the command it runs.
    Parsing leaves a parser as it was (each call gets a fresh namespace), so sharing it changes
    nothing a command sees."""
    parser = build_parser()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(simharness.cli, "build_parser", lambda: parser)
        yield


class Inputs(dict):
    """The tiny inputs, with a short repr for hypothesis's failure reports."""

    def __repr__(self) -> str:
        return "<tiny inputs>"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, run64):
    """A run of a 3-room apartment at 64x48 without an LLM (the session's); its dataset cut to 3 frames."""
    root = tmp_path_factory.mktemp("properties")
    run = root / "run"
    shutil.copytree(run64, run)
    dataset = root / "dataset"
    shutil.copytree(run / "dataset", dataset)
    (dataset / "poses.txt").write_text("".join((dataset / "poses.txt").read_text().splitlines(True)[:3]))
    # The poses the build used are scored against the dataset's: only those of the 3 frames kept.
    used = run / "graph" / "trajectory.txt"
    used.write_text("".join(used.read_text().splitlines(True)[:3]))
    for folder in (p for p in dataset.iterdir() if p.is_dir()):
        for f in folder.iterdir():
            if int(f.stem) >= 3:
                f.unlink()
    graph = json.loads((run / "graph" / "graph.json").read_text())
    for n in graph["nodes"]:
        # Long arrays no reader checks: corruptions land on what the format defines instead.
        for key in ("descriptor", "class_distribution", "best_views", "frames", "centroid", "errors"):
            n.pop(key, None)
    graph["graph"].pop("config", None)
    corrupt = root / "graph"  # where corrupted graphs go, beside copies of the files the graph names
    shutil.copytree(run / "graph", corrupt)
    assert command(["score", "--gt", str(run / "scene" / "scene.json"), "--pred", str(run / "graph" / "graph.json"),
                    "--dataset", str(dataset), *SAMPLING])[0] == 0
    return Inputs(scene=run / "scene" / "scene.json", graph=graph, corrupt=corrupt / "graph.json",
                  good=run / "graph" / "graph.json", dataset=dataset,
                  metrics=json.loads((run / "metrics.json").read_text()))


@SETTINGS
@given(data=st.data())
def test_a_corrupted_graph_is_scored_or_refused(tiny, data):
    path = tiny["corrupt"]
    path.write_bytes(data.draw(corrupted_json(tiny["graph"])))
    rc, out, err = command(["score", "--gt", str(tiny["scene"]), "--pred", str(path), *SAMPLING])
    assert_clean(rc, out, err)
    if rc == 0:
        assert out.startswith("objects: precision ")
    with tempfile.TemporaryDirectory() as tmp:
        rc_export, out, err = command(["export", str(path), "--spark", f"{tmp}/dsg.json"])
        assert_clean(rc_export, out, err)
        # One validator: what score refuses as a graph, export refuses too.
        if rc == 2 and "graph" in err.split("error:", 1)[1]:
            assert rc_export == 2


@SETTINGS
@given(data=st.data(), side=st.sampled_from(["metrics", "baseline"]))
def test_a_corrupted_metrics_file_is_checked_or_refused(tiny, data, side):
    with tempfile.TemporaryDirectory() as tmp:
        good, bad = Path(tmp) / "good.json", Path(tmp) / "bad.json"
        good.write_text(json.dumps(tiny["metrics"]))
        bad.write_bytes(data.draw(corrupted_json(tiny["metrics"])))
        metrics, baseline = (bad, good) if side == "metrics" else (good, bad)
        rc, out, err = command(["check", str(metrics), "--baseline", str(baseline)])
    assert_clean(rc, out, err, ok=(0, 1))
    if rc in (0, 1):
        assert out.splitlines()[-1].startswith("ok:" if rc == 0 else "FAILED:")


SPEC_FIELDS = [f.name for f in ApartmentSpec.__dataclass_fields__.values() if f.name != "seed"]
CORRUPT_SPEC_VALUES = st.one_of(
    st.integers(-3, 12).map(str), st.floats(allow_nan=True, allow_infinity=True).map(str), st.text(max_size=12),
    st.sampled_from(["kitchen,,bedroom", ",,kitchen,,", "kitchen,kitchen", "12x9", "-3x4", "nanxnan", "0x0", "1e9x2",
                     "bathroom", " ", "x"]))
#: Values near the valid ones, so that some corrupted specs are still valid and get generated.
PLAUSIBLE = {"floors": ["1", "2"], "rooms": ["3", "4", "6"], "program": ["kitchen,bathroom,bedroom", "living_room"],
             "footprint": ["10x8", "7x6"]}


def _plausible(name: str) -> st.SearchStrategy[str]:
    if name in PLAUSIBLE:
        return st.sampled_from(PLAUSIBLE[name])
    default = getattr(ApartmentSpec(), name)
    return st.sampled_from([f"{default:g}", f"{default * 0.8:g}", f"{default * 1.2:g}"])


@SETTINGS
@given(data=st.data())
def test_a_corrupted_spec_generates_or_is_refused(data):
    names = data.draw(st.lists(st.sampled_from(SPEC_FIELDS), min_size=1, max_size=3, unique=True))
    argv = ["generate", "--stats", "--seeds", "1", "--preset", "tiny"]
    for name in names:
        value = data.draw(st.one_of(_plausible(name), CORRUPT_SPEC_VALUES))
        argv.append(f"--{name.replace('_', '-')}={value}")
    rc, out, err = command(argv)
    assert_clean(rc, out, err)
    if rc == 0:
        assert "1 apartments in" in out


def _dataset_files(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())


@st.composite
def corrupted_dataset(draw, root: Path, into: Path) -> str:
    """A copy of the dataset at `root` in `into` with one file corrupted; returns what was done."""
    shutil.copytree(root, into)
    rel = draw(st.sampled_from(_dataset_files(root)))
    path = into / rel
    ops = ["delete", "truncate", "overwrite", "extra frame", "device"]
    if path.suffix == ".json":
        ops += ["json"] * 3
    if path.suffix == ".png":
        ops += ["8-bit", "resized", "rgba"]
    if path.suffix == ".txt":
        ops += ["token"] * 3
    op = draw(st.sampled_from(ops))
    data = path.read_bytes()
    if op == "delete":
        path.unlink()
    elif op == "device":
        path.unlink()
        path.symlink_to("/dev/zero")  # read until memory ran out before
    elif op == "truncate":
        path.write_bytes(data[:draw(st.integers(0, max(len(data) - 1, 0)))])
    elif op == "overwrite":
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        path.write_bytes(data[:at] + draw(st.binary(min_size=1, max_size=8)) + data[at + 8:])
    elif op == "extra frame":
        shutil.copy(path, path.with_name(f"000003{path.suffix}") if path.stem.isdigit() else path.parent / "000099.png")
    elif op == "json":
        path.write_bytes(draw(corrupted_json(json.loads(data))))
    elif op == "token":
        tokens = data.decode().split(" ")
        i = draw(st.integers(0, len(tokens) - 1))
        tokens[i] = draw(st.sampled_from(["nan", "inf", "x", "", "1e308", "-0", "0 0", "\n"]) | st.text(max_size=4))
        path.write_text(" ".join(tokens))
    else:
        image = Image.open(io.BytesIO(data))
        image = {"8-bit": lambda: image.convert("L"), "rgba": lambda: image.convert("RGBA"),
                 "resized": lambda: image.resize((image.width + 1, image.height))}[op]()
        image.save(path)
    return f"{op} {rel}"


@SETTINGS
@given(data=st.data())
def test_a_corrupted_dataset_is_scored_or_refused(tiny, data):
    with tempfile.TemporaryDirectory() as tmp:
        what = data.draw(corrupted_dataset(tiny["dataset"], Path(tmp) / "dataset"))
        rc, out, err = command(["score", "--gt", str(tiny["scene"]), "--pred", str(tiny["good"]),
                                "--dataset", f"{tmp}/dataset", *SAMPLING])
    assert_clean(rc, out, err)
    if what.startswith(("delete poses.txt", "delete intrinsics.json", "extra frame rgb/", "extra frame depth/",
                         "device poses.txt", "device intrinsics.json", "device depth/", "device instance/")):
        assert rc == 2, what


def _scene_folder(tmp: str, tiny, json_bytes: bytes | None = None, glb_bytes: bytes | None = None) -> Path:
    """A scene folder in `tmp`: the tiny run's scene.json and scene.glb, or the bytes given for either."""
    folder = Path(tmp) / "scene"
    folder.mkdir()
    source = tiny["scene"].parent
    (folder / "scene.json").write_bytes(json_bytes if json_bytes is not None else (source / "scene.json").read_bytes())
    (folder / "scene.glb").write_bytes(glb_bytes if glb_bytes is not None else (source / "scene.glb").read_bytes())
    return folder


def _read_scene_clean(folder: Path) -> bool:
    """Whether `scenes.read_scene` reads `folder`; a refusal is a `ScenesError` naming the file, never another."""
    from scenes import ScenesError, read_scene

    try:
        scene = read_scene(folder)
    except ScenesError as e:
        assert "scene.json" in str(e) or "scene.glb" in str(e), str(e)
        event("read_scene refused")
        return False
    assert scene.rooms and scene.floors and len(scene.object_meshes) == len(scene.objects)
    event("read_scene read")
    return True


@SETTINGS
@given(data=st.data())
def test_a_corrupted_scene_json_is_read_and_scored_or_refused(tiny, data):
    doc = json.loads(tiny["scene"].read_text())
    with tempfile.TemporaryDirectory() as tmp:
        folder = _scene_folder(tmp, tiny, json_bytes=data.draw(corrupted_json(doc)))
        read = _read_scene_clean(folder)
        rc, out, err = command(["score", "--gt", str(folder), "--pred", str(tiny["good"]), *SAMPLING])
    assert_clean(rc, out, err)
    assert (rc == 0) == read, err[-500:]  # score --gt reads the scene as read_scene does


@st.composite
def corrupted_glb(draw, data: bytes) -> bytes:
    """scene.glb bytes cut, overwritten (its JSON chunk or its binary buffer) or emptied."""
    how = draw(st.sampled_from(["truncate", "overwrite json", "overwrite buffer", "overwrite header", "empty"]))
    json_end = 20 + int.from_bytes(data[12:16], "little")  # glTF: 12-byte header, then the JSON chunk
    if how == "truncate":
        return data[:draw(st.integers(0, len(data) - 1))]
    if how == "empty":
        return b""
    lo, hi = {"overwrite json": (20, json_end), "overwrite buffer": (json_end, len(data)),
              "overwrite header": (0, 20)}[how]
    # A position spread over the whole range (drawn integers crowd at its ends), so that overwritten
    # vertices, indices and accessors all occur.
    at = lo + draw(st.integers(0, 2**31)) * 7919 % (hi - lo)
    new = draw(st.binary(min_size=1, max_size=8))
    return data[:at] + new + data[at + len(new):]  # the same length: offsets and chunk sizes still hold


@SETTINGS
@given(data=st.data())
def test_a_corrupted_scene_glb_is_read_and_scored_or_refused(tiny, data):
    glb = data.draw(corrupted_glb((tiny["scene"].parent / "scene.glb").read_bytes()))
    with tempfile.TemporaryDirectory() as tmp:
        folder = _scene_folder(tmp, tiny, glb_bytes=glb)
        read = _read_scene_clean(folder)
        rc, out, err = command(["score", "--gt", str(folder), "--pred", str(tiny["good"]), *SAMPLING])
    assert_clean(rc, out, err)
    assert (rc == 0) == read, err[-500:]


def _requests() -> list:
    """Five distinct requests a prior mock answers (one prompt per floor of a made-up home)."""
    import prompts
    from sg_pipeline.llm.port import ChatRequest, Message

    out = []
    for k in range(5):
        p = prompts.render("floor_annotate", floor=f"F{k}", rooms="kitchen, bedroom"[:8 + k])
        out.append(ChatRequest((Message("system", p.system), Message("user", p.user)), template=p.template))
    return out


@pytest.fixture(scope="module")
def answers(tmp_path_factory):
    """A recording of the prior mock's answers to `_requests`, a cache of them, and the answers."""
    from sg_pipeline.llm.cache import CachedLLM
    from simharness.llm.mocks import PriorLLM, RecordingLLM

    root = tmp_path_factory.mktemp("answers")
    requests = _requests()
    recorder = RecordingLLM(PriorLLM(), root / "recording.jsonl")
    cached = CachedLLM(PriorLLM(), root / "cache")
    texts = [recorder.chat(r).text for r in requests]
    assert [cached.chat(r).text for r in requests] == texts
    return Inputs(recording=root / "recording.jsonl", cache=root / "cache", requests=requests, texts=texts)


@st.composite
def damaged_lines(draw, lines: list[str]) -> bytes:
    """The lines of a JSON-lines file with one of them corrupted (structurally or byte-wise), or the
    whole file's bytes cut or overwritten."""
    if draw(st.integers(0, 3)) == 0:
        data = "".join(line + "\n" for line in lines).encode()
        at = draw(st.integers(0, len(data) - 1))
        return data[:at] if draw(st.booleans()) else data[:at] + draw(st.binary(min_size=1, max_size=4)) + data[at + 4:]
    k = draw(st.integers(0, len(lines) - 1))
    new = draw(corrupted_json(json.loads(lines[k])))
    return b"".join((line.encode() if i != k else new.replace(b"\n", b" ")) + b"\n" for i, line in enumerate(lines))


@SETTINGS
@given(data=st.data())
def test_a_corrupted_replay_file_answers_or_is_refused(answers, data):
    from sg_pipeline.errors import ReplayMissError
    from simharness.errors import UsageError
    from simharness.llm.backends import make_llm

    lines = answers["recording"].read_text().splitlines()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "recording.jsonl"
        path.write_bytes(data.draw(damaged_lines(lines)))
        try:
            llm = make_llm(f"replay:{path}")
        except UsageError as e:
            assert str(path) in str(e), str(e)  # the message names the file (and the line where it can)
            event("refused")
            return
    event("read")
    for request, text in zip(answers["requests"], answers["texts"]):
        try:
            assert isinstance(llm.chat(request).text, str)
        except ReplayMissError:
            event("a miss")  # the damaged line's key no longer matches its request


def _whole_entry(doc) -> bool:
    """Whether a cache entry's document is whole: an object with a text, and token counts where it has usage."""
    if not isinstance(doc, dict) or not isinstance(doc.get("text"), str) or not isinstance(doc.get("usage", {}), dict):
        return False
    tokens = [doc.get("usage", {}).get(k, 0) for k in ("prompt_tokens", "completion_tokens")]
    return all(isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in tokens)


@SETTINGS
@given(data=st.data(), how=st.sampled_from(["json", "bytes", "folder", "device", "empty"]))
def test_a_corrupted_cache_entry_is_a_miss_or_its_answer(answers, data, how):
    from sg_pipeline.llm.cache import CachedLLM
    from simharness.llm.mocks import PriorLLM

    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        shutil.copytree(answers["cache"], cache)
        llm = CachedLLM(PriorLLM(), cache)
        k = data.draw(st.integers(0, len(answers["requests"]) - 1))
        entry = llm.path(answers["requests"][k])
        text = entry.read_bytes()
        entry.unlink()
        doc = None
        if how == "json":
            damaged = data.draw(corrupted_json(json.loads(text)))
            entry.write_bytes(damaged)
            with contextlib.suppress(ValueError):
                doc = json.loads(damaged)
        elif how == "bytes":
            at = data.draw(st.integers(0, len(text) - 1))
            entry.write_bytes(text[:at] + data.draw(st.binary(min_size=1, max_size=4)))
        elif how == "folder":
            entry.mkdir()
        elif how == "device":
            entry.symlink_to("/dev/zero")  # was read until memory ran out
        else:
            entry.write_bytes(b"")
        try:
            got = [llm.chat(r).text for r in answers["requests"]]
        except OSError as e:
            assert how == "folder" and str(entry) in str(e)  # a miss whose answer cannot be stored there
            return
    want = list(answers["texts"])
    if _whole_entry(doc):
        want[k] = doc["text"]  # still a whole entry: its (changed) answer is the cache's
    event("a hit" if llm.stats.misses == 0 else "a miss")
    assert got == want and llm.stats.hits + llm.stats.misses == len(want)
