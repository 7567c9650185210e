"""``executor-bench``: speed-up of a reference render and an ε sweep with 1 vs N local Ray workers (pip install '.[ray]')."""

from __future__ import annotations

from .. import cliargs as A
from .common import out_dir, resolve, results_root, scene_arg, user_errors


def run(args) -> int:
    from ..executor_bench import run
    s = resolve(args)
    out = out_dir(args, results_root() / "executors" / s.name)
    with user_errors(ValueError, RuntimeError, ImportError):
        res = run(s, out, args.workers, args.probe_spp, args.probe_passes, args.width, args.values, args.spp_single,
                  args.scene)
    for r in res["rows"]:
        print(f"{r['workers']} worker(s): reference ×{r['reference_speedup']:.2f}, sweep ×{r['sweep_speedup']:.2f}")
    print(f"wrote {out / 'executor-bench.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--workers", type=A.workers, nargs="+", default=[1, 2])
    sp.add_argument("--width", type=A.pixels, default=180)
    sp.add_argument("--probe-spp", type=A.spp, default=64, help="spp of the timed reference render")
    sp.add_argument("--probe-passes", type=A.passes, default=8, help="passes of the timed reference render")
    A.former(sp, "--ref-spp", "probe_spp", type=A.spp)
    A.former(sp, "--ref-passes", "probe_passes", type=A.passes)
    sp.add_argument("--values", type=A.number(0, 1e12), nargs="+", default=[0.0, 0.2, 1.0, 5.0], help="the sweep's ε values")
    sp.add_argument("--spp-single", type=A.spp, default=1024, help="spp of the sweep's (cached) reference")
    A.former(sp, "--sweep-ref-spp", "spp_single", type=A.spp)
    sp.add_argument("--out", help="output directory (default results/executors/NAME)")
