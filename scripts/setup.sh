#!/usr/bin/env bash
# Idempotent set-up of everything the testbed needs on a fresh Debian 12 machine:
#   * Debian packages: Mesa's EGL + llvmpipe (headless OpenGL 4.5 for the fast
#     path) and libllvm19 (Dr.Jit's LLVM backend aborts with "Cannot select
#     fminimum" on Debian's default LLVM 15), and Chromium (the HDR viewer's
#     browser test, headless);
#   * a project virtual environment .venv with the Python packages from PyPI.
# Re-running it does nothing that is already done.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(libllvm19 libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 chromium)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null || { echo "[setup] need root (or sudo) to apt-get install ${missing[*]}" >&2; exit 1; }
    SUDO=sudo
  fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PY=${PYTHON:-python3}
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  echo "[setup] Python >= 3.11 is required ($PY is $("$PY" --version 2>&1))" >&2; exit 1
fi
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$PY" -m venv .venv
fi
stamp=$(sha256sum pyproject.toml | cut -c1-16)
if [ "$(cat .venv/.setup-stamp 2>/dev/null)" != "$stamp" ]; then
  echo "[setup] installing Python packages into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e '.[test,ray]'
  echo "$stamp" > .venv/.setup-stamp
fi
