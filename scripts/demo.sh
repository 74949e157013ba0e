#!/usr/bin/env bash
# The main job: set up, then for one seed generate a furnished two-floor apartment, render it as an
# RGB-D dataset along the robot's tours, build its 3D scene graph (all five layers) with the prior LLM
# mock, score every layer against the ground truth and write the report; export the graph to
# Spark-DSG; run the room-polling study (typical labels chosen on apartments 1-35, scored on 36-70).
# Usage: scripts/demo.sh [SEED] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
seed=${1:-1}
out=${2:-out/demo}
# --resume: a second demo into the same folder goes on with it (an output folder is never overwritten).
.venv/bin/simharness run --seed "$seed" --preset two-floor --size 320x240 --llm prior --out "$out" --quiet --resume
.venv/bin/simharness export "$out/graph/graph.json" --spark "$out/graph/spark_dsg.json"
.venv/bin/simharness eval-polling --seeds 36-70 --calibration-seeds 1-35 --llm prior --out "$out/polling" --quiet
echo "open $out/report.md: metrics of every layer, true and predicted rooms side by side, the confusion matrix"
echo "of room labels and the time per stage; $out/scene/ holds the ground truth (scene.json, scene.glb, map.png),"
echo "$out/dataset/ the RGB-D dataset, $out/graph/ the scene graph (graph.json, spark_dsg.json for Hydra's tools),"
echo "$out/metrics.json the scores (compare runs with: simharness check NEW --baseline OLD);"
echo "$out/polling/report.md is the room-polling study (prior LLM mock, object-list and structure prompts side by"
echo "side; typical labels chosen on apartments 1-35, scored on 36-70)"
