#!/usr/bin/env bash
# Render every preset with the fast path under each model, into OUT (EXR + sidecar), for a bitwise before/after
# check of a refactor: `bash scripts/preset_frames.sh /tmp/a; <change>; bash scripts/preset_frames.sh /tmp/b;
# compare each pair of EXRs (python scripts/compare_frames.py /tmp/a /tmp/b). Usage: preset_frames.sh OUT [WIDTH]
set -euo pipefail
out=${1:?usage: preset_frames.sh OUT [WIDTH]}
width=${2:-120}
py=${PYTHON:-.venv/bin/python}
mkdir -p "$out"
export TESTBED_CACHE=${TESTBED_CACHE:-$out/cache}
configs=(
  "default|"
  "octaves|--multiple-scattering octaves"
  "transport|--multiple-scattering transport"
  "diffusion|--multiple-scattering diffusion"
  "diffusion-cloud|--multiple-scattering diffusion-cloud"
  "sun2005|--glow sun2005"
  "raymarch-nolod|--transmittance raymarch --lod off"
  "layers|--extra-layers --epsilon 0.05"
)
for preset in tiny fig5 fig6a fig6b fig6c fig6d fig6e fig6f fig7; do
  for c in "${configs[@]}"; do
    name=${c%%|*}; flags=${c#*|}
    f="$out/$preset-$name.exr"
    [ -s "$f" ] && continue
    # shellcheck disable=SC2086
    $py -m experiments render "$preset" --renderer fastpath --width "$width" --out "$f" $flags >/dev/null
    echo "$preset $name"
  done
done
