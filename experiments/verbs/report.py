"""``report``: one static HTML page over results/ (results/index.html)."""

from __future__ import annotations

from .. import cliargs as A
from .common import results_root


def run(args) -> int:
    from ..report import run
    out = run(A.in_dir("--results", args.results) if args.results else results_root())  # checked: it is read
    print(f"report: {out}")
    return 0


def add_options(sp) -> None:
    pass
