#!/usr/bin/env bash
# Makes the D4RL-style datasets of deploy/datasets/<task>.yaml into data/ (git-ignored) with
# hipode-collect; files that exist and match their recipe are kept. Builds the two tools if
# they are missing. Options go to hipode-make-datasets (--help), e.g.
#   deploy/make-datasets.sh                                  # every kind of every task at D4RL size
#   deploy/make-datasets.sh --task hopper --kind medium-replay --scale 0.2 # the main job's embedded default
#   deploy/make-datasets.sh --default                        # the same, as the hopper recipe names it
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ! -x build/bin/hipode-make-datasets || ! -x build/bin/hipode-collect ]]; then
  [[ -f build/CMakeCache.txt ]] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >&2
  cmake --build build -j"$(nproc 2>/dev/null || echo 2)" --target hipode-make-datasets hipode-collect >&2
fi
exec build/bin/hipode-make-datasets "$@"
