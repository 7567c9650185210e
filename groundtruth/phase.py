"""The exact per-channel mixture phase function of air and cloud, as a Mitsuba plugin.

Where air and cloud share a point x, the scattered light is the σ_s-weighted
mixture of their phase functions, and the weights differ per wavelength sample
(Rayleigh ∝ λ⁻⁴, haze ∝ λ^−α, cloud grey):

    p(x, λ) = w_c(x, λ) p_HG(g_c) + (1 − w_c(x, λ)) [w_R(λ) p_R + (1 − w_R(λ)) p_HG(g_M)],

    w_c = σ_s,cloud / (σ_s,cloud + σ_s,air),   w_R = σ_s,Rayleigh / σ_s,air.

Mitsuba's ``blendphase`` takes one scalar weight per point, not one per
channel, so it cannot represent this; this plugin does, exactly: ``eval_pdf``
returns the per-channel value, and sampling picks a lobe with the
channel-averaged weights and divides by the matching mixture pdf (unbiased).
w_c(x, λ) is an RGB ``gridvolume`` on the same grid as the medium (absent for
pure air). The lobes are Mitsuba's own ``hg`` and ``rayleigh`` plugins, so the
angle convention is Mitsuba's (g > 0 scatters forward).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi


class MixturePhase(mi.PhaseFunction):
    """Plugin ``mixturephase``: properties ``rayleigh_weight`` (RGB w_R), ``haze_g``,
    and optionally ``cloud_g`` with ``cloud_weight`` (an RGB volume of w_c)."""

    def __init__(self, props):
        mi.PhaseFunction.__init__(self, props)
        self.w_r = mi.Color3f(props["rayleigh_weight"])
        self.haze = mi.load_dict({"type": "hg", "g": float(props["haze_g"])})
        self.rayleigh = mi.load_dict({"type": "rayleigh"})
        self.has_cloud = "cloud_weight" in props
        if self.has_cloud:
            self.cloud_weight = props["cloud_weight"]
            self.cloud = mi.load_dict({"type": "hg", "g": float(props["cloud_g"])})
        self.m_flags = mi.PhaseFunctionFlags.Anisotropic

    def _weights(self, mei, active):
        """Per-channel lobe weights (cloud, Rayleigh, haze) and their channel means (lobe probabilities)."""
        if self.has_cloud:
            wc = mi.Color3f(self.cloud_weight.eval(mei, active))
        else:
            wc = mi.Color3f(0.0)
        wr = (1.0 - wc) * self.w_r
        wh = (1.0 - wc) * (1.0 - self.w_r)
        return wc, wr, wh, dr.mean(wc), dr.mean(wr)

    def eval_pdf(self, ctx, mei, wo, active=True):
        wc, wr, wh, pc, pr = self._weights(mei, active)
        vr, pdf_r = self.rayleigh.eval_pdf(ctx, mei, wo, active)
        vh, pdf_h = self.haze.eval_pdf(ctx, mei, wo, active)
        value = wr * vr + wh * vh
        pdf = pr * pdf_r + (1.0 - pc - pr) * pdf_h
        if self.has_cloud:
            vc, pdf_c = self.cloud.eval_pdf(ctx, mei, wo, active)
            value += wc * vc
            pdf += pc * pdf_c
        return value, pdf

    def sample(self, ctx, mei, sample1, sample2, active=True):
        wc, wr, wh, pc, pr = self._weights(mei, active)
        wo_r, _, _ = self.rayleigh.sample(ctx, mei, sample1, sample2, active)
        wo_h, _, _ = self.haze.sample(ctx, mei, sample1, sample2, active)
        wo = dr.select(sample1 < pc + pr, wo_r, wo_h)
        if self.has_cloud:
            wo_c, _, _ = self.cloud.sample(ctx, mei, sample1, sample2, active)
            wo = dr.select(sample1 < pc, wo_c, wo)
        value, pdf = self.eval_pdf(ctx, mei, wo, active)
        weight = dr.select(pdf > 0, value / pdf, 0.0)
        return wo, weight, pdf

    def to_string(self):
        return f"MixturePhase[rayleigh_weight={self.w_r}, cloud={self.has_cloud}]"


def register() -> None:
    """Register ``mixturephase`` for the current variant."""
    mi.register_phase("mixturephase", lambda props: MixturePhase(props))
