#!/usr/bin/env bash
# The main job: set up, generate a furnished two-floor apartment with its ground truth and map, render
# it as an RGB-D dataset along the robot's tours, build and score its scene graph, and run the room-polling
# study with the prior LLM mock.
# Usage: scripts/demo.sh [SEED] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
seed=${1:-1}
out=${2:-out/demo}
.venv/bin/simharness generate --seed "$seed" --preset two-floor --out "$out"
.venv/bin/simharness render --scene "$out" --out "$out/dataset" --size 320x240 --robot-fps 1 --quiet
.venv/bin/simharness build "$out/dataset" --out "$out/graph" --llm prior --quiet
.venv/bin/simharness score --gt "$out/dataset/scene.json" --pred "$out/graph/graph.json" --dataset "$out/dataset" \
  --out "$out/metrics.json"
.venv/bin/simharness eval-polling --seeds 1-35 --llm prior --out "$out/polling" --quiet
echo "open $out/map.png to see the apartment; $out/scene.json is its ground truth, $out/scene.glb its meshes;"
echo "$out/dataset/ is its RGB-D dataset along the robot's tours; $out/graph/graph.json its scene graph,"
echo "scored in $out/metrics.json;"
echo "$out/polling/report.md is the room-polling study (prior LLM mock, 35 apartments)"
