"""``ms-summary``: the cloud's octave setting with the lowest mean relative error over finished ms-study grids (results/ms-study/summary.json)."""

from __future__ import annotations

from .. import cliargs as A
from .common import results_root, user_errors


def run(args) -> int:
    from ..ms_summary import run
    root = results_root() / "ms-study"
    out = A.out_file("--out", args.out, (".json",)) if args.out else root / "summary.json"
    with user_errors(ValueError, FileNotFoundError):
        res = run(root, args.studies, out)
    print(f"chosen cloud octaves {res['chosen']['octaves']}; wrote {out}")
    return 0


def add_options(sp) -> None:
    from ..ms_summary import STUDIES
    sp.add_argument("--studies", nargs="+", default=list(STUDIES), help="ms-study folders under results/ms-study")
    sp.add_argument("--out", help="output JSON (default results/ms-study/summary.json)")
