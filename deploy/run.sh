#!/usr/bin/env bash
# The main job on its embedded default: the whole pipeline of deploy/pipelines/default.yaml
# (hopper medium-replay-like data made from deploy/behaviour/ if missing, one producer, two
# HIPODE augmenter shards on Fast DDS and Cyclone DDS, three learners), started by hipode-launch.
# Prints the progress of every stage, then the summary table; results in runs/default-<time>/.
# Extra arguments go to hipode-launch (e.g. --run-dir runs/mine, --set learn_steps=100000).
# The bus demonstration of earlier versions: deploy/bus-demo.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
# The dashboard (a browser on the URL printed first) on port 8080; --dashboard off, or another port, after.
exec build/bin/hipode-launch deploy/pipelines/default.yaml --dashboard 8080 "$@"
