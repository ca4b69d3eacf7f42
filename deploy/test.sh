#!/usr/bin/env bash
# Runs hipode's test suite: installs what is missing, builds, runs ctest.
# Extra arguments go to ctest, e.g.  ./deploy/test.sh -R Interop   or   -L bus
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
mkdir -p build
./deploy/build.sh
# Two at a time: each process test uses its own DDS domain. A test that fails is run once more
# (--repeat until-pass:2): whole-process DDS tests on a loaded 2-core machine have failed once
# in about ten full runs (docs/results.md, "Flakes"); the first failure and its output stay in
# the log, so a flake is reported, and a test that fails twice fails the suite.
ctest --test-dir build --output-on-failure -j2 --timeout 600 --repeat until-pass:2 "$@"
