"""Interop: our datasets and ground truth in the layouts other pipelines and their evaluators read,
their graphs imported for scoring, and rerun recordings to watch a run.

One module per format: ``dataset_*.py`` (dataset layouts, registry in `datasets`), ``gt_*.py``
(ground truth for evaluators, registry in `ground_truth`), ``import_*.py`` (graphs made elsewhere,
registry in `imports`) and `recording` (rerun).
"""
