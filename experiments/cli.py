"""``python -m experiments <verb>``: the testbed's command line.

One sub-command per row of :data:`experiments.verbs.VERBS`, each verb a module of :mod:`experiments.verbs`.

Library code raises; only this module turns :class:`scene.SceneError` and
:class:`experiments.errors.UserError` into a one-line message and exit code 2.
"""

from __future__ import annotations

import argparse
import os
import sys

import scene

from . import cliargs as A
from .errors import UserError
from .verbs import VERBS
from .verbs.common import ROOTS, Terminated, resolve, results_root  # noqa: F401 (the API the tests and the default job use)
from .verbs.default_job import default_steps  # noqa: F401


def build_parser() -> argparse.ArgumentParser:
    """The parser: one sub-command per verb, each with the runtime's roots (:data:`ROOTS`)."""
    p = A.Parser(prog="python -m experiments", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="verb", required=True)
    for name, help_text, verb in VERBS:
        sp = sub.add_parser(name, help=help_text)
        verb.add_options(sp)
        for flag, env, default, what in ROOTS:
            sp.add_argument(flag, metavar="DIR", help=f"{what} (sets ${env}; default: ${env}, else {default} here)")
        sp.set_defaults(func=verb.run)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    before = {env: os.environ.get(env) for _, env, _, _ in ROOTS}
    try:
        for flag, env, _, _ in ROOTS:  # a root given as a flag sets its variable, which the libraries read
            value = getattr(args, flag[2:], None)
            if value:
                os.environ[env] = str(A.out_dir(flag, value).resolve())
        return args.func(args)
    except (scene.SceneError, UserError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except Terminated:
        print("terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        for env, value in before.items():  # this call's roots end with it (the tests call main in-process)
            if value is None:
                os.environ.pop(env, None)
            else:
                os.environ[env] = value
