"""The Mitsuba 3 volumetric path-traced reference of the same physical scene.

Not built yet (its issue adds the Mitsuba scene conversion, single and
multiple scattering, passes and the reference cache). Consumes :mod:`scene`;
never imports :mod:`fastpath`.
"""
