#!/usr/bin/env bash
# Installs the headless browser the UI tests (pytest -m ui, tests/test_explorer_ui.py) drive:
# Debian's chromium and chromium-driver. Idempotent: does nothing when both are there.
set -euo pipefail
missing=()
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
command -v chromedriver >/dev/null 2>&1 || missing+=(chromium-driver)
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-browser: chromium and chromedriver already installed ($(chromium --version 2>/dev/null || echo chromium))"
  exit 0
fi
echo "install-browser: installing ${missing[*]} (needed by the UI tests)"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "install-browser: not root and no sudo: install ${missing[*]} by hand" >&2; exit 1; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends chromium chromium-driver
echo "install-browser: installed $(chromium --version 2>/dev/null || echo chromium)"
