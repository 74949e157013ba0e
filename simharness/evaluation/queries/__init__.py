"""The paper's second experiment: semantic search and task queries over a scene graph, generated
from ground truth and scored against it.

- `generate`: query sets with their expected answers, from a scene.json document.
- `score`: one search result against its query (success, rank, hierarchy levels).
- `study`: every query on the ground-truth and built graphs, with and without descriptions.
- `report`: results.json, report.md and plots.
"""
