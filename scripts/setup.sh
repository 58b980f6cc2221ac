#!/usr/bin/env bash
# Installs every package the project needs (build, run, test): Debian's, then the npm packages of
# the MCAP interoperability and live-view tests. Idempotent; `apt-get update` runs first whenever anything is missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
packages=(
  build-essential cmake ccache pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libsimbody-dev libeigen3-dev libfmt-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libspdlog-dev
  libzstd-dev liblz4-dev zlib1g-dev
  libgtest-dev libgmock-dev
  graphviz gnuplot-nox iproute2 iputils-ping ethtool procps rt-tests stress-ng tshark
  cyclonedds-dev cyclonedds-tools
  openssl libssl-dev
  libwebsocketpp-dev libasio-dev
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Any Node.js with npm will do (the machine may bring its own); Debian's otherwise.
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # tshark's package asks whether non-root users may capture: they may not (no setuid dumpcap).
  echo "wireshark-common wireshark-common/install-setuid boolean false" | debconf-set-selections
  apt-get -o DPkg::Lock::Timeout=600 update -qq
  apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}"
fi
# The Node tests' packages, exactly as their package-lock.json pins them.
for node_dir in tests/interop tests/tools/live_view; do
  dir="$root/$node_dir"
  if [ ! -f "$dir/node_modules/.package-lock.json" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules/.package-lock.json" ]; then
    echo "setup: npm ci in $node_dir"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
  fi
done
