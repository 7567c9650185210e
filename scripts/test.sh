#!/usr/bin/env bash
# README command 2: set up, then run the default test suite (not the `slow` ones).
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m slow`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The set-up above installs llvmpipe and LLVM 19: a missing GL context or
# llvm_ad_rgb variant is then a broken install, and the backend fixtures fail
# instead of skipping.
export TESTBED_REQUIRE_BACKENDS=1
exec .venv/bin/python -m pytest "$@"
