#!/usr/bin/env bash
# Headless Chromium for the viewer tests (tests/test_viz.py opens the saved HTML replays in it).
# Debian/Ubuntu: installs the distribution's chromium package when it is missing (as root, or through sudo).
set -eu
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" -eq 0 ]; then SUDO=""; elif command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
  echo "install_chromium.sh: Chromium is missing and neither root nor sudo is available: install the 'chromium' package" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
