#!/usr/bin/env bash
# Install what the project needs on a fresh Debian/Ubuntu machine with Python 3.10+.
#   bash scripts/install.sh app    # the desktop app (Qt, PyVista) and the headless tools
#   bash scripts/install.sh test   # the same plus pytest, pytest-qt and Xvfb for the viewer tests
# System packages are installed with apt-get when run as root (or with sudo when available).
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-app}"
PY="${PYTHON:-python3}"

pkgs=(libgl1 libegl1 libglib2.0-0 libfontconfig1 libdbus-1-3 libxkbcommon0 libxkbcommon-x11-0
      libxcb-cursor0 libxcb-icccm4 libxcb-image0 libxcb-keysyms1 libxcb-randr0 libxcb-render-util0
      libxcb-shape0 libxcb-xinerama0 libxcb-xkb1 libxcb-xfixes0 libx11-xcb1 libxrender1 libxi6)
[ "$what" = test ] && pkgs+=(xvfb xauth)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/pip install -q --upgrade pip >/dev/null 2>&1 || true
# torch is pinned to 2.13.0 (pyproject.toml): pip takes the CPU wheel where it is set up with one (the project's
# machines: a local wheel); elsewhere PyPI's default build (on Linux the multi-GB CUDA one, which runs on the CPU too)
if [ "$what" = test ]; then
  .venv/bin/pip install -q -e ".[test]"
else
  .venv/bin/pip install -q -e ".[app]"
fi
echo "installed ($what) into .venv"
