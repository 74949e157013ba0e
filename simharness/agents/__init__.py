"""Agents: policies that act in the world on the pipeline's own map.

They read observations (pose, images, the goal's text), the scene graph they are handed and their
own 2D map, and never ground truth: no module here imports `scenes`, the evaluation, or the
world's internals (tests/simharness/agents/test_no_ground_truth.py checks it).

- `maps`: the agent's map type (a 2D grid per floor; built, or the harness's oracle).
- `planner`: shortest paths on it for a round robot, with replanning.
- `drive`: a path driven with the env's discrete actions.
- `protocol`: the `TaskAgent` contract (what an agent is built with, told, and reports).
- `goals`: graph nodes placed on the map, and where to stop with a target in view.
- `graph_agent`: the agent that searches the graph through the LLM port and drives to the answer.
- `registry`: agents by name (`AGENTS`) and users' own by ``module:Class``.
"""
