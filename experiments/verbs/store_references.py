"""``store-references``: render (or take from the cache) the references of the error-regression tests into tests/references."""

from __future__ import annotations

from ..errors import UserError


def run(args) -> int:
    from ..regression import CASES, store
    unknown = sorted(set(args.cases) - {c.name for c in CASES})
    if unknown:
        raise UserError(f"store-references {unknown[0]}: not a case; the cases are {', '.join(c.name for c in CASES)}")
    for case in CASES:
        if args.cases and case.name not in args.cases:
            continue
        print(f"{case.name}: stored {store(case, render=True)}")
    return 0


def add_options(sp) -> None:
    sp.add_argument("cases", nargs="*", help="case names (default: all of experiments.regression.CASES)")
