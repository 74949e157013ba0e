"""Semantic search and task queries over a scene graph through the LLM port, in the manner of SayPlan.

The LLM sees the collapsed graph as JSON (the building, its floors and their rooms, with labels,
room descriptions and which rooms adjoin) and, one step at a time, expands a room or a floor to
see its objects, contracts one to keep the prompt short, or answers with node ids: a ranked list
(``[]`` for "there is none"), a count, or a path of rooms. Steps and tokens are bounded. Options
hide object descriptions (layer 2) and room descriptions (layer 3), the paper's ablation.

Nothing a model answers can crash a search: a reply that is not JSON, names a node the graph does
not have, or breaks the reply format, and a search that runs out of steps or tokens, each end the
search as failed with its reason (`SearchResult.failure`, ``"<reason>: <detail>"``, reasons in
`FAILURES`). It reads only a graph.json, never ground truth, so it runs on real robot graphs.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import prompts
from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.llm.batch import chat_many
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message

#: The forms an answer takes, and how the prompt asks for each.
FORMS: dict[str, str] = {
    "nodes": "node ids, best match first ([] if there is none)",
    "count": "a count, and the ids of the nodes counted",
    "path": "a path of room ids from the start room to the goal room",
}
#: Why a search failed; `SearchResult.failure` starts with one of these.
FAILURES = ("no_json", "bad_action", "unknown_node", "bad_answer", "too_many_steps", "token_budget", "llm_error")
#: Object relations shown in the graph, from the related object's side ("on": "O4").
RELATIONS = ("on", "in")


@dataclass(frozen=True)
class SearchConfig:
    """How a search runs.

    Attributes
    ----------
    object_descriptions : bool
        Show objects' descriptions and attributes (state, affordances, colour); else only their class.
    room_descriptions : bool
        Show rooms' descriptions; else only their labels (none for a room polling left unlabeled).
    max_steps : int
        LLM calls per query; a search that has not answered by then fails.
    max_tokens : int
        Prompt and completion tokens per query; a search that spends more fails.
    reply_tokens : int
        Upper bound on one reply's length.
    temperature : float
        Sampling temperature (the paper: 0.1).
    seed : int
        Sampling seed; repeats of a query differ by it.
    concurrency : int
        Requests in flight at once (one per query; a query's steps follow each other).
    """

    object_descriptions: bool = True
    room_descriptions: bool = True
    max_steps: int = 8
    max_tokens: int = 60000
    reply_tokens: int = 160
    temperature: float = 0.1
    seed: int = 0
    concurrency: int = 8

    def __post_init__(self) -> None:
        if not 1 <= self.max_steps <= 100:
            raise ConfigError(f"search max_steps = {self.max_steps!r}: must be in [1, 100]")
        if self.max_tokens < 1:
            raise ConfigError(f"search max_tokens = {self.max_tokens!r}: must be >= 1")


@dataclass(frozen=True)
class SearchTask:
    """One query to search for.

    Attributes
    ----------
    key : str
        A name for the query (carried into its result, never shown to the model).
    text : str
        The query in words.
    form : str
        One of `FORMS`.
    """

    key: str
    text: str
    form: str = "nodes"

    def __post_init__(self) -> None:
        if self.form not in FORMS:
            raise ConfigError(f"search form {self.form!r}: must be one of {', '.join(FORMS)}")


@dataclass(frozen=True)
class SearchResult:
    """The outcome of one search.

    Attributes
    ----------
    nodes : tuple of str
        The answered node ids, best first (empty: "there is none", or no answer).
    count : int or None
        The answered count (``count`` form).
    path : tuple of str
        The answered rooms (``path`` form).
    failure : str or None
        ``"<reason>: <detail>"`` (reason in `FAILURES`) when the search failed, else None.
    calls : int
        LLM calls made.
    prompt_tokens, completion_tokens : int
        Tokens as the backend counted them.
    expanded : int
        Rooms expanded over the search (a floor counts its rooms).
    actions : tuple of str
        The steps taken, in words (``"expand R3"``, ``"answer O7"``).
    """

    key: str
    nodes: tuple[str, ...] = ()
    count: int | None = None
    path: tuple[str, ...] = ()
    failure: str | None = None
    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    expanded: int = 0
    actions: tuple[str, ...] = ()

    @property
    def reason(self) -> str | None:
        return self.failure.split(":", 1)[0] if self.failure else None

    def signature(self) -> str:
        """The answer as one string, for comparing repeats (a failure is its reason)."""
        if self.failure:
            return f"failed:{self.reason}"
        return json.dumps([list(self.nodes), self.count, list(self.path)])


class GraphView:
    """What of a graph the search shows: floors, rooms, their objects, adjacency and relations."""

    def __init__(self, graph: SceneGraph) -> None:
        g = graph.g
        self.graph = graph
        self.nodes = set(g.nodes)
        self.floors = [f["id"] for f in graph.nodes(Layer.FLOORS)]
        self.rooms = {r["id"]: r for r in graph.nodes(Layer.ROOMS)}
        buildings = graph.nodes(Layer.BUILDING)
        self.building = buildings[0]["id"] if buildings else "B0"
        self.floor_rooms: dict[str | None, list[str]] = {f: [] for f in self.floors}
        self.room_objects: dict[str | None, list[str]] = {r: [] for r in self.rooms}
        self.adjacent: dict[str, list[str]] = {r: [] for r in self.rooms}
        self.relations: dict[str, dict[str, str]] = {}
        for rid in self.rooms:
            ups = [n for n in g.neighbors(rid) if g.nodes[n]["layer"] == Layer.FLOORS]
            self.floor_rooms.setdefault(ups[0] if ups else None, []).append(rid)
            self.adjacent[rid] = [n for n in g.neighbors(rid)
                                  if n in self.rooms and g.edges[rid, n].get("kind") == "adjacent"]
        for o in graph.nodes(Layer.OBJECTS):
            ups = [n for n in g.neighbors(o["id"]) if n in self.rooms and g.edges[o["id"], n].get("kind") == "parent"]
            self.room_objects.setdefault(ups[0] if ups else None, []).append(o["id"])
        for a, b, d in g.edges(data=True):
            kind = d.get("kind")
            if kind in RELATIONS and g.nodes[a]["layer"] == Layer.OBJECTS == g.nodes[b]["layer"]:
                subject = d.get("subject") or _subject(g.nodes[a], g.nodes[b], kind)
                other = b if subject == a else a
                self.relations.setdefault(subject, {})[kind] = other
        for lst in (*self.floor_rooms.values(), *self.room_objects.values(), *self.adjacent.values()):
            lst.sort(key=_order)
        self._pieces: dict[tuple, str] = {}

    def expandable(self, node: str) -> list[str]:
        """The rooms that expanding `node` opens: the room itself, or every room of a floor (or of
        the building, whose objects without a room come with it)."""
        if node in self.rooms:
            return [node]
        if node in self.floor_rooms:
            return list(self.floor_rooms[node])
        if node == self.building:
            return [r for rooms in self.floor_rooms.values() for r in rooms] + [self.building]
        return []

    def serialise(self, expanded: set[str], config: SearchConfig) -> str:
        """The graph as compact JSON, rooms in `expanded` with their objects.

        Built from per-room pieces that are made once per view (a search sends the same rooms
        over and over), byte for byte what ``json.dumps`` of the whole would give.
        """
        flags = (config.object_descriptions, config.room_descriptions)
        floors = []
        for fid in [*self.floors, *([None] if self.floor_rooms.get(None) else [])]:
            label = self.graph.g.nodes[fid].get("label") if fid is not None else None
            rooms = ",".join(self._room(r, r in expanded, flags) for r in self.floor_rooms[fid])
            floors.append(f'{{"id":{_dump(fid)},"label":{_dump(label)},"rooms":[{rooms}]}}')
        text = f'{{"id":{_dump(self.building)},"floors":[{",".join(floors)}]'
        loose = self.room_objects.get(None) or []
        if loose:
            objs = f'[{",".join(self._object(o, flags[0]) for o in loose)}]' if self.building in expanded \
                else '"collapsed"'
            text += f',"objects without a room":{objs}'
        return text + "}"

    def _room(self, rid: str, open_: bool, flags: tuple[bool, bool]) -> str:
        key = (rid, open_, flags)
        if key not in self._pieces:
            d = self.rooms[rid]
            out = {"id": rid, "label": d.get("label")}
            if flags[1] and d.get("description"):
                out["description"] = d["description"]
            out["adjacent"] = self.adjacent[rid]
            text = _dump(out)[:-1]
            objs = f'[{",".join(self._object(o, flags[0]) for o in self.room_objects.get(rid, []))}]' if open_ \
                else '"collapsed"'
            self._pieces[key] = f'{text},"objects":{objs}}}'
        return self._pieces[key]

    def _object(self, oid: str, described: bool) -> str:
        key = (oid, described)
        if key not in self._pieces:
            d = self.graph.g.nodes[oid]
            out = {"id": oid, "label": d.get("label")}
            out.update(self.relations.get(oid, {}))
            if described:
                a = d.get("attributes") or {}
                if d.get("description"):
                    out["description"] = d["description"]
                for k in ("state", "affordances", "attributes"):
                    if a.get(k):
                        out[k] = a[k]
            self._pieces[key] = _dump(out)
        return self._pieces[key]


def _dump(x) -> str:
    return json.dumps(x, separators=(",", ":"))


def _order(node_id: str) -> tuple[str, int]:
    tail = node_id[1:]
    return (node_id[:1], int(tail) if tail.isdigit() else -1)


def _subject(a: dict, b: dict, kind: str) -> str:
    """Which of two related objects is on (the higher) or in (the smaller) the other, where the
    edge does not say."""
    if kind == "on":
        return a["id"] if a["position"][2] >= b["position"][2] else b["id"]

    def volume(d: dict) -> float:
        ext = (d.get("bbox") or {}).get("extents") or [0.0, 0.0, 0.0]
        return float(ext[0]) * float(ext[1]) * float(ext[2])
    return a["id"] if volume(a) <= volume(b) else b["id"]


def parse_reply(text: str) -> dict | str:
    """The action of a reply, or ``"<reason>: <detail>"`` when it is none. Never raises."""
    if not isinstance(text, str):
        return "no_json: the reply is not text"
    body = text.strip()
    fence = re.search(r"```(?:json)?\s*(.*?)```", body, re.S)
    if fence:
        body = fence.group(1).strip()
    doc = None
    for candidate in (body, body[body.find("{"):body.rfind("}") + 1] if "{" in body else ""):
        try:
            doc = json.loads(candidate)
            break
        except (json.JSONDecodeError, ValueError):
            continue
    if doc is None:
        return f"no_json: {_clip(text)!r}"
    if not isinstance(doc, dict) or doc.get("action") not in ("expand", "contract", "answer"):
        return f"bad_action: {_clip(text)!r} is no expand, contract or answer"
    return doc


def _clip(text: str, n: int = 80) -> str:
    t = " ".join(str(text).split())
    return t if len(t) <= n else t[:n] + "..."


@dataclass
class _State:
    task: SearchTask
    expanded: set[str] = field(default_factory=set)
    memory: list[str] = field(default_factory=list)
    result: SearchResult | None = None
    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    opened: int = 0

    def finish(self, **kw) -> None:
        self.result = SearchResult(self.task.key, calls=self.calls, prompt_tokens=self.prompt_tokens,
                                   completion_tokens=self.completion_tokens, expanded=self.opened,
                                   actions=tuple(self.memory), **kw)


def _request(view: GraphView, s: _State, config: SearchConfig, steps_left: int) -> ChatRequest:
    p = prompts.render("graph_search", query=s.task.text, form=FORMS[s.task.form],
                       graph=view.serialise(s.expanded, config), memory="; ".join(s.memory) or "none",
                       steps=steps_left)
    return ChatRequest((Message("system", p.system), Message("user", p.user)), temperature=config.temperature,
                       seed=config.seed, max_tokens=config.reply_tokens, template=p.template)


def _step(view: GraphView, s: _State, reply: ChatResponse | LLMError, config: SearchConfig) -> None:
    s.calls += 1
    if isinstance(reply, LLMError):
        s.finish(failure=f"llm_error: {reply}")
        return
    s.prompt_tokens += reply.usage.prompt_tokens
    s.completion_tokens += reply.usage.completion_tokens
    action = parse_reply(reply.text)
    if isinstance(action, str):
        s.finish(failure=action)
        return
    kind = action["action"]
    if kind in ("expand", "contract"):
        node = action.get("node")
        rooms = view.expandable(node) if isinstance(node, str) else []
        if not rooms:
            s.finish(failure=f"unknown_node: {node!r} is no room, floor or building of the graph ({kind})")
            return
        if kind == "expand":
            new = [r for r in rooms if r not in s.expanded]
            s.opened += len([r for r in new if r in view.rooms])
            s.expanded.update(rooms)
            n = sum(len(view.room_objects.get(r, [])) for r in rooms)
            s.memory.append(f"expand {node} ({n} objects)")
        else:
            s.expanded.difference_update(rooms)
            s.memory.append(f"contract {node}")
    else:
        _answer(view, s, action)
    if s.result is None and s.prompt_tokens + s.completion_tokens > config.max_tokens:
        s.finish(failure=f"token_budget: {s.prompt_tokens + s.completion_tokens} tokens spent, "
                         f"more than {config.max_tokens}")


def _answer(view: GraphView, s: _State, action: dict) -> None:
    form = s.task.form
    if form == "nodes" and "nodes" not in action:
        s.finish(failure=f"bad_answer: {_clip(json.dumps(action))} has no nodes (use [] for none)")
        return
    nodes = action.get("nodes", [])
    if not isinstance(nodes, list) or not all(isinstance(n, str) for n in nodes):
        s.finish(failure=f"bad_answer: nodes {_clip(json.dumps(nodes))} is not a list of node ids")
        return
    unknown = [n for n in nodes if n not in view.nodes]
    if unknown:
        s.finish(failure=f"unknown_node: {unknown[0]!r} is not a node of the graph (answer)")
        return
    if form == "count":
        count = action.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            s.finish(failure=f"bad_answer: count {count!r} is not a whole number >= 0")
            return
        s.memory.append(f"answer {count}")
        s.finish(nodes=tuple(nodes), count=count)
    elif form == "path":
        path = action.get("path")
        if not isinstance(path, list) or not path or not all(isinstance(n, str) for n in path):
            s.finish(failure=f"bad_answer: path {_clip(json.dumps(path))} is not a list of room ids")
            return
        bad = [n for n in path if n not in view.rooms]
        if bad:
            s.finish(failure=f"unknown_node: {bad[0]!r} is not a room of the graph (path)")
            return
        s.memory.append("answer " + " ".join(path))
        s.finish(path=tuple(path))
    else:
        s.memory.append("answer " + (" ".join(nodes) or "none"))
        s.finish(nodes=tuple(nodes))


def search_many(llm: LLM, graph: SceneGraph | GraphView, tasks: Sequence[SearchTask],
                config: SearchConfig = SearchConfig(), *,
                progress: Callable[[int], None] | None = None) -> list[SearchResult]:
    """Search for every task in `graph`; results in the order of `tasks`.

    Steps go out in rounds: the next step of every unfinished search at once, through the
    bounded-concurrency fan-out. `progress`, if given, is called with 1 per finished search.
    """
    view = graph if isinstance(graph, GraphView) else GraphView(graph)
    states = [_State(t) for t in tasks]
    for step in range(config.max_steps):
        active = [s for s in states if s.result is None]
        if not active:
            break
        reqs = [_request(view, s, config, config.max_steps - step) for s in active]
        for s, reply in zip(active, chat_many(llm, reqs, concurrency=config.concurrency)):
            _step(view, s, reply, config)
            if s.result is not None and progress is not None:
                progress(1)
    for s in states:
        if s.result is None:
            s.finish(failure=f"too_many_steps: no answer after {config.max_steps} steps")
            if progress is not None:
                progress(1)
    return [s.result for s in states]
