"""Studies that start runs: they sit above the run (`simharness.run`), which they call to build the
graphs they evaluate.

- `queries`: the query study over generated apartments, each rendered and built by a run first;
- `tasks`: the task study over generated apartments, each rendered and built by a run first.
"""
