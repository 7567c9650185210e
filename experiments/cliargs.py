"""Typed command-line values and output paths, checked before any work starts.

A flag that aliases a scene field takes that field's range from :mod:`scene.spec`
(``--width`` is ``camera.width``, ``--seed`` is ``reference.seed``), so one value has
one allowed range wherever it is given. A bad value ends the run with one line
naming the flag and its range, and exit code 2 (:class:`Parser`).
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from scene import spec

from .errors import UserError

PIXELS = (1, spec.MAX_PIXELS)
"""Image width or height in pixels: ``camera.width`` / ``camera.height``."""
SPP = (1, spec.MAX_SPP)
"""Samples per pixel of a reference: ``reference.spp``."""
SEED = (0, spec.MAX_REFERENCE_SEED)
"""Base seed of a reference: ``reference.seed`` (pass p uses seed · 1000 + p, a 32-bit seed)."""
PASSES = (1, 1000)
"""Independent passes of a reference (the seed scheme gives each a distinct seed below 1000)."""
WORKERS = (1, 1024)
"""Processes of a local pool or CPUs of a local Ray instance."""
REPEATS = (1, 1000)
"""Timed repetitions of a benchmark."""
FRAMES = (1, 100000)
"""Frames of a camera path."""
SOURCES = (1, 1_000_000)
"""Point sources of the glow benchmark."""


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default in ``--help``, except an unset one (None, False: the help says what then)."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error (``error: --width: 0: must be an integer in [1, 16384]``, exit 2)
    and the defaults shown in ``--help``."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"error: {message.removeprefix('argument ')}\n")


def integer(lo: int, hi: int):
    """An argparse type: an integer in [lo, hi] (``16.5`` and ``1e3`` are refused, not rounded)."""
    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            value = None
        if value is None or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text}: must be an integer in [{lo}, {hi}]")
        return value
    parse.__name__ = "integer"
    parse.bounds = (lo, hi)  # what the bad-input tests probe
    return parse


def number(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False):
    """An argparse type: a finite number in the interval (open ends marked)."""
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (lo < value if lo_open else lo <= value) and \
            (value < hi if hi_open else value <= hi)
        if not ok:
            raise argparse.ArgumentTypeError(f"{text}: must be a number in {left}{lo:g}, {hi:g}{right}")
        return value
    parse.__name__ = "number"
    parse.bounds = (lo, hi)
    return parse


pixels = integer(*PIXELS)
spp = integer(*SPP)
seed = integer(*SEED)
passes = integer(*PASSES)
workers = integer(*WORKERS)
repeats = integer(*REPEATS)
frames = integer(*FRAMES)
sources = integer(*SOURCES)


def _writable_ancestor(flag: str, path: Path) -> None:
    """Raise unless the nearest existing ancestor of ``path`` is a directory a file can be made in
    (probed with a temporary file that is removed at once)."""
    anc = path.parent
    while not anc.exists():
        anc = anc.parent
    if not anc.is_dir():
        raise UserError(f"{flag} {path}: {anc} is a file, not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=anc, prefix=".write-probe-")
    except OSError as e:
        raise UserError(f"{flag} {path}: cannot write under {anc} ({e.strerror})") from None
    os.close(fd)
    os.unlink(probe)


def out_dir(flag: str, text: str) -> Path:
    """An output directory: absent (made later) or a directory, under a writable one."""
    path = Path(text).absolute()
    if path.exists() and not path.is_dir():
        raise UserError(f"{flag} {text}: is a file; give a directory")
    _writable_ancestor(flag, path)
    return path


def out_file(flag: str, text: str, suffixes: tuple[str, ...]) -> Path:
    """An output file with one of ``suffixes``, not a directory, under a writable directory."""
    path = Path(text).absolute()
    if path.is_dir():
        raise UserError(f"{flag} {text}: is a directory; give a file path ending in {' or '.join(suffixes)}")
    if path.suffix.lower() not in suffixes:
        raise UserError(f"{flag} {text}: must end in {' or '.join(suffixes)}")
    _writable_ancestor(flag, path)
    return path


def in_dir(flag: str, text: str) -> Path:
    """An existing input directory."""
    path = Path(text)
    if not path.is_dir():
        raise UserError(f"{flag} {text}: must be an existing directory")
    return path


FIELD_ALIASES = "field_aliases"
"""The namespace attribute in which :func:`alias` records which flag sets which scene field."""


def alias(parser: argparse.ArgumentParser, flag: str, field: str, help: str, **kwargs) -> None:
    """Add ``flag`` as an alias of the scene field ``field`` (e.g. ``--epsilon`` of ``fastpath.epsilon``): it
    defaults to the scene's value, and the verb folds it into the scene (``experiments.verbs.common.resolve``), so the
    TOML written beside a result records it. ``field`` 'fragment:ms-{}' applies the named fragment
    ``ms-<value>`` instead (:func:`scene.with_fragment`)."""
    action = parser.add_argument(flag, default=argparse.SUPPRESS, help=f"{help} (sets {field.replace('{}', 'VALUE')}; "
                                                          "default: the scene's)", **kwargs)
    table = dict(parser.get_default(FIELD_ALIASES) or {})
    table[action.dest] = field
    parser.set_defaults(**{FIELD_ALIASES: table})


class _Former(argparse.Action):
    """A former spelling of an option: sets the new option's ``dests`` and is not shown in ``--help``."""

    def __init__(self, option_strings, dest, dests=(), **kwargs):
        self.dests = dests
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        for d in self.dests:
            setattr(namespace, d, values)


def former(parser: argparse.ArgumentParser, flag: str, dests: str | tuple[str, ...], **kwargs) -> None:
    """Accept ``flag``, a former spelling, as the option(s) ``dests`` (the commands results recorded still run),
    without listing it in ``--help``."""
    parser.add_argument(flag, action=_Former, dest=f"_former_{flag[2:].replace('-', '_')}",
                        dests=(dests,) if isinstance(dests, str) else dests, default=argparse.SUPPRESS,
                        help=argparse.SUPPRESS, **kwargs)
