"""User-facing errors of the command line (printed as one line, exit code 2)."""


class UserError(Exception):
    """A mistake in what the user asked for (a missing file, a verb whose renderer is not built yet...)."""
