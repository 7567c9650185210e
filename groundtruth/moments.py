"""Per-channel first and second moments of any nested integrator, as AOVs.

Mitsuba's own ``moment`` integrator stores its moments in XYZ (it converts
the RGB radiance before squaring), from which per-channel RGB second moments
cannot be recovered. This wrapper records, for every camera sample, the
radiance L (R, G, B) and its per-channel square as six AOVs; with the box
filter the film averages them over each pixel's samples, giving E[L] and
E[L²] per pixel and channel, hence the variance of the pixel mean.
"""

from __future__ import annotations

import mitsuba as mi

AOV_NAMES = ["m1.R", "m1.G", "m1.B", "m2.R", "m2.G", "m2.B"]


class ChannelMoments(mi.SamplingIntegrator):
    """Plugin ``channelmoments`` with one child integrator ``nested``."""

    def __init__(self, props):
        mi.SamplingIntegrator.__init__(self, props)
        self.nested = props["nested"]

    def sample(self, scene, sampler, ray, medium=None, active=True):
        L, valid, _ = self.nested.sample(scene, sampler, ray, medium, active)
        c = mi.Color3f(L)
        return L, valid, [c.x, c.y, c.z, c.x * c.x, c.y * c.y, c.z * c.z]

    def aov_names(self):
        return AOV_NAMES

    def to_string(self):
        return f"ChannelMoments[{self.nested}]"


def register() -> None:
    mi.register_integrator("channelmoments", lambda props: ChannelMoments(props))
