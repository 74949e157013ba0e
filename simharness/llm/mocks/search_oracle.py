"""`oracle` for semantic search: answers every query from ground truth in one step (the upper bound).

It finds the query by the ``Query:`` line of the prompt and answers the reply the study prepared
for it from the ground truth (`simharness.evaluation.queries.study.oracle_answers`): the right node ids, the
count or a shortest route, in the ids of the graph searched.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping

from sg_pipeline.errors import LLMError
from sg_pipeline.llm.port import ChatRequest, ChatResponse
from simharness.llm.mocks.reading import respond


class SearchOracleLLM:
    """The search `oracle` over a table of query texts and their right replies (JSON objects)."""

    model = "simharness-search-oracle"

    def __init__(self, answers: Mapping[str, dict]) -> None:
        self.answers = dict(answers)

    @property
    def name(self) -> str:
        return "mock:search-oracle@1"

    def chat(self, request: ChatRequest) -> ChatResponse:
        m = re.search(r"^Query: (.+)$", request.prompt, re.M)
        if not m or m.group(1).strip() not in self.answers:
            raise LLMError(f"search oracle: no ground truth for query {m.group(1) if m else None!r} "
                           f"({len(self.answers)} queries known)")
        return respond(json.dumps({"action": "answer", **self.answers[m.group(1).strip()]}), request, self.model)
