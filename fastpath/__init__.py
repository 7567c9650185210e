"""The paper's hardware method (Dobashi, Yamamoto, Nishita) in moderngl over headless EGL, and measured
extensions beyond it.

Consumes :mod:`scene`; never imports :mod:`groundtruth`. Every setting comes from the storm's scene
(``[fastpath]``, :class:`scene.FastpathSettings`). Radiance is W km⁻² sr⁻¹ at 675 / 520 / 460 nm.

    import scene, fastpath
    storm = scene.build_storm(scene.load("experiments/scenes/fig5.toml"))
    frame = fastpath.render(storm)            # a Frame: composite, named layers, stage times
    r = fastpath.FastRenderer()               # or keep one renderer (its GL context and precomputations)
    frames = [r.render(scene.with_fastpath(storm, epsilon=e)) for e in (0.0, 0.2)]
"""

from .renderer import FastRenderer, Frame

__all__ = ["FastRenderer", "Frame", "render"]


def render(storm, width: int | None = None, height: int | None = None, **kwargs) -> Frame:
    """One frame of ``storm`` with a renderer of its own (see :meth:`FastRenderer.render`); a sequence of
    frames should keep one :class:`FastRenderer`, whose precomputations carry over."""
    return FastRenderer().render(storm, width, height, **kwargs)
