"""Agents: policies that act in the world on the pipeline's own map.

They read observations (pose, images, the goal's text), the scene graph they are handed and their
own 2D map, and never ground truth: no module here imports `scenes`, the evaluation, or the
world's internals (tests/simharness/agents/test_no_ground_truth.py checks it).

- `maps`: the agent's map type (a 2D grid per floor; built, or the harness's oracle).
- `planner`: shortest paths on it for a round robot, with replanning.
"""
