"""Mitsuba 3 references of the same physical scene: stock ``volpath`` and the testbed's own estimators,
single and multiple scattering, rendered in resumable passes and cached.

Consumes :mod:`scene`; never imports :mod:`fastpath`. Radiance is W km⁻² sr⁻¹ at 675 / 520 / 460 nm.

    import scene, groundtruth
    storm = scene.build_storm(scene.load("experiments/scenes/tiny.toml"))
    settings = groundtruth.ReferenceSettings.of(storm.scene.reference, width=64, height=48)
    ref = groundtruth.render_reference(storm, settings)     # mean, variance, sidecar
    groundtruth.export_xml(storm, "out/tiny")               # the scene in stock Mitsuba 3 XML
"""

from .mitsuba_xml import MitsubaExport, export_xml
from .reference import MissingReference, Reference, ReferenceSettings
from .reference import reference as render_reference

__all__ = ["MissingReference", "MitsubaExport", "Reference", "ReferenceSettings", "export_xml", "render_reference"]
