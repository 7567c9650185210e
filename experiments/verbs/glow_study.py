"""``glow-study``: glow table accuracy vs size/spacing and what the truncation T keeps."""

from __future__ import annotations

import numpy as np

from .. import cliargs as A
from .common import out_dir, resolve, results_root, scene_arg


def run(args) -> int:
    from ..glow_study import run
    s = resolve(args)
    out = out_dir(args, results_root() / "glow-study" / s.name)
    res = run(s, out, args.width)
    for r in res["table"]:
        print(f"  {r['spacing']:9s} {r['size']:4d}²  max rel. error {r['max_rel_error']:.2e}  "
              f"mean {r['mean_rel_error']:.2e}  precompute {r['precompute_s'] * 1e3:.0f} ms")
    for r in res["sun2005"]:
        print(f"  sun2005 n_xi = {r['n_xi']:4d}{' (default)' if r['default'] else ''}  vs uncut: max rel. error "
              f"{r['max_rel_error_vs_uncut']:.2e}  mean {r['mean_rel_error_vs_uncut']:.2e}")
    for r in res["truncation"]:
        print(f"  T = {r['T_km']:5.1f} km keeps {np.round(r['kept_fraction'], 3).tolist()} of the uncut glow")
    print(f"  T = {res['T_keeping_99_percent_km']:.3g} km keeps 99 % (the scene's T is {s.fastpath.truncation:g} km)")
    print(f"wrote {out / 'study.json'}")
    return 0


def add_options(sp) -> None:
    scene_arg(sp)
    sp.add_argument("--width", type=A.pixels, default=120, help="image width of the comparison")
    sp.add_argument("--out", help="output directory (default results/glow-study/NAME)")
