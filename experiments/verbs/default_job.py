"""``default``: the default experiment (the README's main job)."""

from __future__ import annotations

from .common import results_root


def default_steps() -> list[list[str]]:
    """The default job's verbs, each run through the parser so that their options keep their defaults in one
    place."""
    return [["scene", "fig5"], ["render", "fig5", "--renderer", "fastpath"],
            # its own directory, redone every time (force): the default job always renders what it reports
            ["figures", "fig5", "--out", str(results_root() / "default" / "figures"), "--width", "90",
             "--spp-single", "1024", "--spp-multiple", "16", "--render-reference", "--force"],
            ["report"]]


def run(args) -> int:
    """The README's main job (minutes on 2 cores): the Fig. 5 scene's preview and fast-path frame, the Fig. 5
    figure at 90×60 beside its Mitsuba references (rendered if missing) into results/default/figures/, and
    the report."""
    from ..cli import build_parser
    for argv in default_steps():
        sub = build_parser().parse_args(argv)
        rc = sub.func(sub)
        if rc:
            return rc
    return 0


def add_options(sp) -> None:
    pass
