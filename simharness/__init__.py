"""simharness: the loop around the pipeline: world, robot, LLM mocks, scoring, reports and the CLI.

Its parts, lowest first; a part imports only parts below it (and never one above, not even inside
a function), and no modules import each other in a circle (`tests/test_architecture.py` checks
both):

1. the plumbing every part shares: `errors`, `configs`, `outdir`, `scene_source`, `signals`, `text_table`;
2. `sim`: the simulated world (pybullet world, robot, tours, the gymnasium environments, rendering
   a scene into a dataset, exact geodesics);
3. `llm`: LLM backends, the mocks and the mock server;
4. `agents`: policies that act in the world on the pipeline's own map (they read observations and
   the graph, never ground truth);
5. `evaluation`: scoring, the regression check, studies on given graphs, reports;
6. `run` (and `run_config`, its settings): one apartment generated, rendered, built, scored and reported;
7. `studies`: studies that start runs to build the graphs they evaluate;
8. `suites`: benchmark suites and sweeps over many runs, and their executors;
9. `interop`: exports and imports for other pipelines, recordings;
10. `cli` and `pytest_plugin`: the entry points.
"""

__version__ = "0.1.0"
