"""LLM mocks: backends that answer the rendered prompt text like a model would, through the same
port as a real LLM, so CI runs exactly the code path of a real backend.

- `oracle`: answers from ground truth (the upper bound; plumbing tests).
- `prior`: a simulated LLM with its own common-sense knowledge of rooms and objects.
- `replay`: answers recorded from a real backend.
"""

from simharness.llm.mocks.oracle import OracleLLM, RoomTruth, oracle_for_graph
from simharness.llm.mocks.prior import PriorConfig, PriorLLM
from simharness.llm.mocks.replay import RecordingLLM, ReplayLLM

__all__ = ["OracleLLM", "PriorConfig", "PriorLLM", "RecordingLLM", "ReplayLLM", "RoomTruth", "oracle_for_graph"]
