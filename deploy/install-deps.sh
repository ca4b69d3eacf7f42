#!/usr/bin/env bash
# Installs the Debian packages hipode needs, skipping those already present.
#   deploy/install-deps.sh          build, tests and the pipeline
#   deploy/install-deps.sh --bench  also what the benchmarks compare against (OpenBLAS; PyTorch is in the base set)
#   deploy/install-deps.sh --fuzz   also clang with libFuzzer and the sanitizer runtimes (deploy/fuzz.sh)
# Needs root (or sudo) and Debian 12's apt sources.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libfastrtps-dev fastddsgen fastdds-tools default-jre-headless   # Fast DDS 2.9 and its IDL generator (Java)
  cyclonedds-dev cyclonedds-tools                                  # Cyclone DDS 0.10, idlc and ddsperf
  libeigen3-dev libmujoco-dev libmujoco-samples libopencv-dev libhdf5-dev
  libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri                # offscreen rendering (EGL surfaceless)
  nlohmann-json3-dev libyaml-cpp-dev libcli11-dev libspdlog-dev libxxhash-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-torch iproute2                     # the Python door (common/python) and its PyTorch learner; iproute2: network namespaces
  python3-h5py                                                     # deploy/experiments' scripts that read D4RL files
  openssl libssl-dev                                               # DDS Security: make-security.sh, the files' check
  libboost-dev                                                     # Boost.Beast: hipode-dashboard's HTTP server
  chromium fonts-dejavu-core                                       # the dashboard's tests, in a real (headless) browser
)
if [[ "${1:-}" == "--bench" ]]; then
  packages+=(libopenblas0-pthread)
fi
if [[ "${1:-}" == "--fuzz" ]]; then
  packages+=(clang libclang-rt-14-dev)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then SUDO=sudo; else
    echo "install-deps: not root and no sudo; run as root: apt-get install ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
