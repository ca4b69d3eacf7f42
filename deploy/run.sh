#!/usr/bin/env bash
# The main job on its embedded default. For now (the pipeline stages are being
# built, see docs/): a bus demonstration that moves 500 000 transitions
# through every Fast DDS / Cyclone DDS pairing and prints the accounting.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
mkdir -p build
./deploy/build.sh
exec ./deploy/bus-demo.sh "$@"
