#!/usr/bin/env bash
# Idempotent set-up on Debian or Ubuntu: system packages through apt-get (with sudo unless root),
# the virtual environment in .venv/, and the project installed into it. Quick when all is there.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '[setup] %s\n' "$*" >&2; }

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

apt_install() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing system packages: ${missing[*]}"
  as_root apt-get update -qq
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

# A Python >= 3.11 that can make virtual environments.
good_python() { "$1" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1; }
find_python() {
  for p in "${PYTHON:-}" python3 python3.13 python3.12 python3.11; do
    [ -n "$p" ] && command -v "$p" >/dev/null 2>&1 && good_python "$p" && { command -v "$p"; return 0; }
  done
  return 1
}

# Off-screen rendering: EGL with Mesa's llvmpipe (CPU) or a GPU driver, and OSMesa as the fallback;
# Open3D (TSDF fusion) loads libusb at import.
apt_install libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libosmesa6 libusb-1.0-0

PY=$(find_python || true)
if [ -z "$PY" ]; then
  apt_install python3 python3-venv python3-pip
  PY=$(find_python || true)
  if [ -z "$PY" ]; then
    v=$(python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || echo "?")
    [ "$v" != "?" ] && apt_install "python$v-venv" || true
    PY=$(find_python || true)
  fi
  [ -n "$PY" ] || { log "error: need Python >= 3.11 with venv (found python3 $(python3 --version 2>&1))"; exit 1; }
fi

if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c 'import sys' >/dev/null 2>&1; then
  log "creating .venv with $PY"
  rm -rf .venv
  "$PY" -m venv .venv
fi

# Reinstall only when the dependency list changed.
stamp=".venv/.simharness-$(sha256sum pyproject.toml | cut -c1-16)"
if [ ! -f "$stamp" ] || ! .venv/bin/python -c 'import scenes, simharness' >/dev/null 2>&1; then
  log "installing the project and its dependencies into .venv"
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]'
  rm -f .venv/.simharness-*
  touch "$stamp"
fi
