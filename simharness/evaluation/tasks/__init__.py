"""The task study: the query study's queries executed by the robot in the simulator, scored by
success and SPL against exact ground truth.

- `targets`: footprints, success zones and visibility of the targets (ground truth).
- `episodes`: the episodes (start, targets, geodesic), seeded and versioned, infeasible ones counted.
- `maps`: the maps handed to agents: the pipeline's own, or the ground truth as an oracle.
- `score`: one executed episode against the ground truth (success, SPL, SoftSPL, failure class).
- `study`: the arms, and every episode run through the navigation environment in each.
- `report`: episodes.jsonl, results.json, report.md and the maps of paths.
"""
