"""The one error type of the scene model.

Every validation failure names the field (a dotted path such as
``strokes[1].ratio``), the offending value and the allowed range, so that the
command line can print it as a single line without a traceback.
"""

from __future__ import annotations


class SceneError(ValueError):
    """A scene description (file, dict or parameter) is invalid.

    Attributes:
        field: dotted path of the offending field, e.g. ``camera.fov_deg``.
        value: the offending value (as given).
        allowed: a human-readable statement of the allowed range or values.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")

    def under(self, prefix: str) -> "SceneError":
        """The same error with ``prefix`` prepended to its field path."""
        field = f"{prefix}.{self.field}" if self.field and not self.field.startswith("[") else f"{prefix}{self.field}"
        return SceneError(field, self.value, self.allowed)
