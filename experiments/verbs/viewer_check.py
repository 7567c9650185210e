"""``viewer-check``: open every figure row's HDR comparison page in headless Chromium and work its controls
(experiments.viewer.check); writes results/viewer-check/viewer-check.json and a screenshot per figure."""

from __future__ import annotations

import sys

from scene.atomic import write_json

from ..provenance import provenance
from .common import out_dir, results_root, user_errors


def run(args) -> int:
    from ..browser import BrowserError
    from ..viewer import check
    root = results_root()
    out = out_dir(args, root / "viewer-check")
    pages = sorted(root.glob("figures*/*/viewer/*.html"))
    if not pages:
        print(f"viewer-check: no viewer pages under {root / 'figures'} (run: python -m experiments figures all)",
              file=sys.stderr)
        return 2
    rows, shot_of = [], {}
    with user_errors(BrowserError):
        for p in pages:
            fig = f"{p.parent.parent.parent.name}-{p.parent.parent.name}"
            shot = out / f"{fig}-{p.stem}.png" if fig not in shot_of else None
            shot_of.setdefault(fig, shot)
            r = check(p, shot)
            r["page"] = str(p.relative_to(root))
            if shot is not None:
                r["screenshot"] = str(shot.relative_to(out))
            rows.append(r)
            print(f"{r['page']}: {'ok' if r['ok'] else 'FAILED'}", file=sys.stderr)
    write_json(out / "viewer-check.json", {"pages": rows, "ok": all(r["ok"] for r in rows),
                                           "provenance": provenance()})
    print(f"wrote {out / 'viewer-check.json'}")
    return 0 if all(r["ok"] for r in rows) else 1


def add_options(sp) -> None:
    sp.add_argument("--out", help="output directory (default results/viewer-check)")
