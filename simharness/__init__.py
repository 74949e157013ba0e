"""simharness: the loop around the pipeline: world, robot, LLM mocks, scoring, reports and the CLI."""

__version__ = "0.1.0"
