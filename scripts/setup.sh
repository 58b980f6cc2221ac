#!/usr/bin/env bash
# Installs every Debian package the project needs (build, run, test). Idempotent.
set -euo pipefail
packages=(
  build-essential cmake ccache pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libsimbody-dev libeigen3-dev libfmt-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libspdlog-dev libzstd-dev liblz4-dev zlib1g-dev
  libgtest-dev libgmock-dev
  graphviz iproute2 procps
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get -o DPkg::Lock::Timeout=600 update -qq
  apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}"
fi
