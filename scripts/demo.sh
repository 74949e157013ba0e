#!/usr/bin/env bash
# The main job: set up, then generate a furnished two-floor apartment with its ground truth and map.
# Usage: scripts/demo.sh [SEED] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
seed=${1:-1}
out=${2:-out/demo}
.venv/bin/simharness generate --seed "$seed" --preset two-floor --out "$out"
echo "open $out/map.png to see the apartment; $out/scene.json is its ground truth, $out/scene.glb its meshes"
