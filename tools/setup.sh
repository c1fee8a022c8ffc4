#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs everything plumb needs on Debian 12 (packages with apt-get, Python tools into the
# project-local venv .venv) and does nothing when all of it is already there.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  python3 python3-venv iproute2 util-linux procps systemd
  libeigen3-dev libceres-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev libfmt-dev
  libboost-math-dev  # Boost.Math (header-only): the exact normal and chi-square quantiles
  liblcm-dev liblcm-bin
  libaravis-dev libusb-1.0-0-dev libcamera-dev libv4l-dev libsystemd-dev
  libcli11-dev  # CLI11 (header-only): the command-line parser of plumb and plumbd
  libssl-dev  # OpenSSL libcrypto: HMAC-SHA256 of the signed LCM commands and observations
  libcpp-httplib-dev zlib1g-dev libbrotli-dev  # plumbd's live page (its header needs both)
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format clang-tidy
  opencv-doc  # OpenCV's sample chessboards: the plane/stereo tests compare with OpenCV on them
  chromium  # headless: tests/report_test.py and daemon_live_test open the pages, screenshot them
  clang-14 libclang-rt-14-dev llvm-14
  dpkg-dev file init-system-helpers passwd
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "setup: installing ${#missing[@]} Debian package(s): ${missing[*]}"
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "setup: need root or sudo to install packages" >&2; exit 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${packages[@]}" >/dev/null
fi

venv="$root/.venv"
python_packages=(lcm numpy pyyaml matplotlib)  # matplotlib: `plumb report`
if [[ ! -x "$venv/bin/python" ]]; then
  echo "setup: creating the Python venv $venv"
  /usr/bin/python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import lcm, numpy, yaml, matplotlib" 2>/dev/null; then
  echo "setup: installing Python packages into .venv: ${python_packages[*]}"
  "$venv/bin/pip" install -q --disable-pip-version-check "${python_packages[@]}"
fi
