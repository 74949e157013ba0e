"""Object attributes through the LLM port: an LVLM describes each node's best views, an LLM merges them.

For every node, up to `max_views` crops of its best views go to a vision-language model with the
``object_describe`` prompt (its label and the labels of its three nearest nodes); the answers
then go, as one list, to an LLM with the ``object_summary`` prompt (the paper's
C = LLM(descriptions of all instances, prompt)). Answers are parsed leniently as JSON with the
keys state, predicates, affordances, attributes and operable; a call that failed for good or an
answer that cannot be read is recorded in `NodeAttributes.errors`, never raised.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import prompts
from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.llm.batch import chat_many
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message
from sg_pipeline.objects import ObjectNode
from sg_pipeline.relations import is_operable

#: Nearest other nodes named in a describe prompt.
NEARBY = 3


@dataclass(frozen=True)
class NodeAttributes:
    """What the language models said about one node.

    Attributes
    ----------
    description : str
        The summary answer's text ("" when no summary was obtained).
    state : str or None
        ``"open"``, ``"off"``, ... or None when no model named one.
    predicates : tuple of str
        Relations in words ("the cup is on the table").
    affordances : tuple of str
        What can be done with it ("pick up", "sit on").
    attributes : tuple of str
        Colour, material, size, ...
    operable : bool
        Whether a robot can carry it: the summary's answer if it gave one, else
        `sg_pipeline.relations.is_operable` of the node's label and box.
    descriptions : tuple of str
        The describe answers that succeeded, in view order.
    errors : tuple of str
        Failed calls and unreadable answers, one message each.
    """

    description: str
    state: str | None
    predicates: tuple[str, ...]
    affordances: tuple[str, ...]
    attributes: tuple[str, ...]
    operable: bool
    descriptions: tuple[str, ...] = ()
    errors: tuple[str, ...] = ()


def _request(prompt: prompts.Prompt, images: tuple[bytes, ...], temperature: float, seed: int) -> ChatRequest:
    return ChatRequest((Message("system", prompt.system), Message("user", prompt.user, images)),
                       temperature=temperature, seed=seed, max_tokens=256, template=prompt.template)


def nearby_labels(nodes: Sequence[ObjectNode], k: int = NEARBY) -> list[list[str]]:
    """For each node, the labels of its `k` nearest other nodes by centroid distance, nearest first."""
    if not nodes:
        return []
    c = np.array([n.centroid for n in nodes], dtype=np.float64)
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    np.fill_diagonal(d, np.inf)
    # Stable sort: equal distances keep node order, so prompts are reproducible.
    order = np.argsort(d, axis=1, kind="stable")[:, :min(k, len(nodes) - 1)]
    return [[nodes[j].label for j in row] for row in order]


def annotate(llm: LLM, nodes: Sequence[ObjectNode], crops: Callable[[ObjectNode], list[bytes]], *,
             max_views: int = 3, concurrency: int = 8, temperature: float = 0.1,
             seed: int = 0) -> dict[str, NodeAttributes]:
    """Attributes of every node, keyed by node id.

    Parameters
    ----------
    llm : LLM
        Answers both prompts; the describe requests carry images, so it must be a
        vision-language model for real use.
    nodes : sequence of ObjectNode
        The finalized nodes.
    crops : callable
        ``crops(node)`` -> PNG-encoded RGB crops of the node's best views, best first (only the
        first `max_views` are sent).
    max_views : int
        Describe requests per node (>= 1).
    concurrency : int
        Requests in flight at once.
    temperature, seed : float, int
        Sampling settings of every request.
    """
    if max_views < 1:
        raise ConfigError(f"max_views = {max_views!r}: must be >= 1")
    near = nearby_labels(nodes)
    views = [list(crops(n))[:max_views] for n in nodes]
    texts, errors = _describe(llm, nodes, views, near, concurrency, temperature, seed)
    summaries = _summarise(llm, nodes, texts, concurrency, temperature, seed)
    return {n.id: _node_attributes(n, texts[i], errors[i], summaries.get(i)) for i, n in enumerate(nodes)}


def _describe(llm: LLM, nodes: Sequence[ObjectNode], views: list[list[bytes]], near: list[list[str]],
              concurrency: int, temperature: float, seed: int) -> tuple[list[list[str]], list[list[str]]]:
    """Per node, the texts of its describe answers that succeeded and the messages of those that failed."""
    describe = []
    for n, png_list, others in zip(nodes, views, near):
        p = prompts.render("object_describe", label=n.label, nearby=", ".join(others) or "none")
        describe += [_request(p, (png,), temperature, seed) for png in png_list]
    answers = iter(chat_many(llm, describe, concurrency=concurrency))

    texts: list[list[str]] = []
    errors: list[list[str]] = []
    for n, png_list in zip(nodes, views):
        ok: list[str] = []
        err = [] if png_list else ["no crops of the node's views: nothing to describe"]
        for v in range(len(png_list)):
            a = next(answers)
            if isinstance(a, ChatResponse):
                ok.append(a.text.strip())
            else:
                err.append(f"describe view {v}: {a}")
        texts.append(ok)
        errors.append(err)
    return texts, errors


def _summarise(llm: LLM, nodes: Sequence[ObjectNode], texts: list[list[str]], concurrency: int,
               temperature: float, seed: int) -> dict[int, ChatResponse | LLMError]:
    """The summary answer (or failure) of every node with at least one description, by node index."""
    todo = [i for i, t in enumerate(texts) if t]
    summary = []
    for i in todo:
        listing = "\n".join("- " + " ".join(t.split()) for t in texts[i])
        p = prompts.render("object_summary", label=nodes[i].label, count=len(texts[i]), descriptions=listing)
        summary.append(_request(p, (), temperature, seed))
    return dict(zip(todo, chat_many(llm, summary, concurrency=concurrency)))


def _node_attributes(n: ObjectNode, texts: list[str], errors: list[str],
                     res: ChatResponse | LLMError | None) -> NodeAttributes:
    """One node's attributes from its describe texts, their errors and its summary answer (None: not asked)."""
    parsed, err = [], list(errors)
    for v, t in enumerate(texts):
        doc = parse_answer(t)
        if doc is None:
            err.append(f"describe view {v}: no JSON object in answer {t[:80]!r}")
        else:
            parsed.append(doc)
    description, merged = "", None
    if isinstance(res, ChatResponse):
        description = res.text.strip()
        merged = parse_answer(description)
        if merged is None:
            err.append(f"summary: no JSON object in answer {description[:80]!r}")
    elif res is not None:
        err.append(f"summary: {res}")
    # Without a readable summary, the union of the readable descriptions stands in for it.
    fields = merged if merged is not None else _union(parsed)
    operable = fields.get("operable")
    if not isinstance(operable, bool):
        operable = is_operable(n.label, n.aabb[1] - n.aabb[0])
    return NodeAttributes(description, fields.get("state"), tuple(fields.get("predicates", ())),
                          tuple(fields.get("affordances", ())), tuple(fields.get("attributes", ())),
                          operable, tuple(texts), tuple(err))


def parse_answer(text: str) -> dict | None:
    """The fields of a JSON answer, leniently; None if `text` holds no JSON object.

    Accepts a ```json fence or prose around the object, lists or single strings for the list
    fields, a dict of attributes (``{"colour": "red"}`` -> ``"colour: red"``), and yes/no or
    true/false strings for operable. Returns a dict with any of the keys state (str),
    predicates, affordances, attributes (lists of str) and operable (bool).
    """
    doc = _json_object(text)
    if doc is None:
        return None
    low = {str(k).strip().lower(): v for k, v in doc.items()}
    out: dict = {}
    state = low.get("state")
    if isinstance(state, list):
        state = ", ".join(str(s) for s in state if str(s).strip())
    if isinstance(state, (str, int, float)) and str(state).strip():
        out["state"] = str(state).strip()
    for key in ("predicates", "affordances", "attributes"):
        if key in low:
            out[key] = _strings(low[key])
    op = low.get("operable")
    if isinstance(op, str):
        op = {"yes": True, "true": True, "no": False, "false": False}.get(op.strip().lower().rstrip("."))
    if isinstance(op, bool):
        out["operable"] = op
    return out


def _json_object(text: str) -> dict | None:
    body = text.strip()
    fence = re.search(r"```(?:json)?\s*(.*?)```", body, re.S)
    if fence:
        body = fence.group(1).strip()
    start, end = body.find("{"), body.rfind("}")
    if start < 0 or end <= start:
        return None
    try:
        doc = json.loads(body[start:end + 1])
    except (json.JSONDecodeError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _strings(value: object) -> list[str]:
    if isinstance(value, dict):
        return [f"{k}: {v}" for k, v in value.items()]
    if isinstance(value, (list, tuple)):
        return [str(v).strip() for v in value if str(v).strip()]
    if isinstance(value, str):
        return [s.strip() for s in value.split(",") if s.strip()]
    return [] if value is None else [str(value)]


def _union(docs: list[dict]) -> dict:
    """The fields of several parsed descriptions together: lists in first-seen order, the most
    common state (ties to the first), no operable (none of the describe answers has it)."""
    out: dict = {}
    states = [d["state"] for d in docs if "state" in d]
    if states:
        out["state"] = Counter(states).most_common(1)[0][0]
    for key in ("predicates", "affordances", "attributes"):
        out[key] = list(dict.fromkeys(x for d in docs for x in d.get(key, ())))
    return out
