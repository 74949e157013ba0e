"""`oracle`: answers from ground truth, the upper bound of any LLM (and the plumbing test).

It finds the room by the ``Room:`` line of the prompt and answers its true label, even when the
label is not among the allowed ones (then the vote is invalid, as it should be). For a build, the
harness makes it between the pipeline's two phases (`oracle_for_graph`: the rooms must be segmented
and matched to the true ones first) and hands it in as an ordinary LLM.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass

from scenes.model import Scene
from sg_pipeline.errors import LLMError
from sg_pipeline.graph import SceneGraph
from sg_pipeline.llm.port import ChatRequest, ChatResponse
from simharness.llm.mocks.reading import read, respond


@dataclass(frozen=True)
class RoomTruth:
    """What the oracle knows of a room."""

    label: str
    description: str


class OracleLLM:
    """The `oracle` mock over a table of room keys and their truth."""

    model = "simharness-oracle"

    def __init__(self, truth: Mapping[str, RoomTruth]) -> None:
        self.truth = dict(truth)

    @property
    def name(self) -> str:
        return "mock:oracle@1"

    def chat(self, request: ChatRequest) -> ChatResponse:
        p = read(request.prompt)
        if p.task in ("classify", "vote", "describe_room"):
            if p.room not in self.truth:
                raise LLMError(f"oracle: no ground truth for room {p.room!r} ({len(self.truth)} rooms known)")
            t = self.truth[p.room]
            text = t.label.replace("_", " ") if p.task != "describe_room" else t.description
        elif p.task in ("describe_object", "summarise_object"):
            text = json.dumps({"state": "normal", "predicates": [], "affordances": [], "attributes": [p.subject]})
        else:
            text = "A floor of the home."
        return respond(text, request, self.model)


def oracle_for_graph(scene: Scene, matches: Mapping[str, str | None]) -> OracleLLM:
    """The oracle of a graph's segmented rooms: each predicted room answers as the true room of
    `scene` it is matched to (`matches`, predicted room id -> true room id, as the scorer's
    `simharness.evaluation.scoring.room_overlap(...).best_gt()` gives; the caller matches, since
    the matching is the scorer's and sits above the mocks); a room matched to none has no truth,
    and its calls fail as an LLM's would."""
    gt = {r.id: r for r in scene.rooms}
    truth = {}
    for pred_id, gt_id in matches.items():
        if gt_id is not None:
            r = gt[gt_id]
            truth[pred_id] = RoomTruth(r.label, r.description or f"A {r.label.replace('_', ' ')}.")
    return OracleLLM(truth)
