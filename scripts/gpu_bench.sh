#!/usr/bin/env bash
# The prepared GPU check (README): the fast path on the NVIDIA EGL device and the Mitsuba reference on
# cuda_ad_rgb, timed, with the same commands as on the CPU machine. Needs the project set up
# (scripts/setup.sh) and an NVIDIA GPU; fails with a message, never falls back to the CPU.
#   bash scripts/gpu_bench.sh [OUT_DIR]      (default results/bench-gpu; $OUT on the device machine)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-${OUT:-results/bench-gpu}}"
py=.venv/bin/python
if ! command -v nvidia-smi > /dev/null || ! nvidia-smi -L > /dev/null 2>&1; then
    echo "gpu_bench: no NVIDIA GPU here (nvidia-smi finds none); this check needs one" >&2
    exit 2
fi
mkdir -p "$out"
nvidia-smi -L | tee "$out/gpu.txt"
# fast path: glow and whole frames on the NVIDIA EGL device (context.py refuses to fall back with gpu)
"$py" -m experiments bench fig5 --gl-device gpu --sources 50 500 5000 --frame-kernels raymarch splat \
    --out "$out/fastpath"
# the sunset (Fig. 6e) and the multiple-scattering approximations, one frame each on the same device
"$py" -m experiments render fig6e --renderer fastpath --gl-device gpu --out "$out/fastpath/fig6e"
"$py" -m experiments render fig6e --renderer fastpath --gl-device gpu --multiple-scattering transport \
    --out "$out/fastpath/fig6e-transport"
"$py" -m experiments render fig5 --renderer fastpath --gl-device gpu --multiple-scattering octaves \
    --out "$out/fastpath/fig5-octaves"
"$py" -m experiments render fig5 --renderer fastpath --gl-device gpu --multiple-scattering diffusion \
    --out "$out/fastpath/fig5-diffusion"
# the §4.3 fly-through with and without impostors (the paper's tolerances and a looser C_ang), same device
"$py" -m experiments impostors fig5 --gl-device gpu --c-dist 0.1 --c-ang 5 20 --out "$out/impostors"
# reference: the fig5 single-scattering equiangular reference on cuda_ad_rgb, into a private cache
TESTBED_CACHE="$out/cache" "$py" -m experiments render fig5 --renderer groundtruth --integrator equiangular \
    --scattering single --spp 256 --passes 4 --width 180 --variant cuda_ad_rgb --out "$out/reference/fig5"
# the converged 720×480 single-scattering reference of fig5 (issue #4): time and reached standard error
TESTBED_CACHE="$out/cache" "$py" -m experiments render fig5 --renderer groundtruth --integrator equiangular \
    --scattering single --spp 1024 --passes 8 --width 720 --variant cuda_ad_rgb --out "$out/reference/fig5-720"
# the default multiple-scattering reference (vpl: light tracing through the cloud, virtual point lights in
# the air) on cuda_ad_rgb
TESTBED_CACHE="$out/cache" "$py" -m experiments render tiny --renderer groundtruth --integrator equiangular \
    --sampling vpl --scattering multiple --spp 1024 --passes 4 --width 64 --variant cuda_ad_rgb \
    --out "$out/reference/tiny-vpl"
# the multiple-scattering reference's checks (docs/multiple-scattering.md) on cuda_ad_rgb: the exact fluence
# around a point source, the white furnace, and fig5's convergence of all orders at 180×120
"$py" -m experiments infinite-medium tiny --variant cuda_ad_rgb --albedo 0.9 0.99 0.999 --face 32 --spp 64 \
    --passes 32 --out "$out/infinite-medium"
"$py" -m experiments furnace tiny --variant cuda_ad_rgb --width 64 --passes 32 --out "$out/furnace"
"$py" -m experiments infinite-medium tiny --variant cuda_ad_rgb --albedo 0.9 0.99 --distance 1 3 --face 16 --spp 32 \
    --passes 16 --estimator vpl --out "$out/infinite-medium-vpl"
"$py" -m experiments convergence fig5 --variant cuda_ad_rgb --width 180 --spp 16 --passes 16 \
    --estimator hybrid hybrid-kernel hybrid-rr0.95 product product-kernel directed-kernel vpl vpl-kernel \
    --out "$out/convergence/fig5"
# and at the paper's 720×480, where the image-space kernel estimate pools the most pixels
"$py" -m experiments convergence fig5 --variant cuda_ad_rgb --width 720 --spp 4 --passes 16 \
    --estimator vpl hybrid hybrid-kernel product-kernel --out "$out/convergence/fig5-720"
echo "gpu_bench: wrote $out"
