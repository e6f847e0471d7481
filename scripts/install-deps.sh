#!/usr/bin/env bash
# Installs every Debian 12 package HIDA builds, tests and trains with. Idempotent: a second run
# on a machine that has them all is a no-op apart from apt's own checks.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev libpcl-dev libopencv-dev libusb-1.0-0-dev libv4l-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev
  libsystemd-dev libasound2-dev libpocketsphinx-dev libsphinxbase-dev pocketsphinx-en-us
  libespeak-ng-dev espeak-ng libsndfile1-dev sox libspeexdsp-dev
  flite festival festvox-kallpc16k festvox-kdlpc16k festvox-us-slt-hts
  liblz4-dev libbz2-dev zlib1g-dev libpng-dev libjpeg-dev
  clang libclang-rt-14-dev clang-format
  python3-torch python3-numpy libopenblas0-pthread python3-open3d
  systemd bc man-db dpkg-dev
  libzip-dev sweethome3d sweethome3d-furniture
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
