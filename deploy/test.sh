#!/usr/bin/env bash
# Runs hipode's test suite: installs what is missing, builds, runs ctest.
# Extra arguments go to ctest, e.g.  ./deploy/test.sh -R Interop   or   -L bus
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
mkdir -p build
./deploy/build.sh
# Two at a time: each process test uses its own DDS domain.
ctest --test-dir build --output-on-failure -j2 --timeout 600 "$@"
