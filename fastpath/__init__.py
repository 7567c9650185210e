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

__all__ = ["FastRenderer", "Frame", "render"]


def __getattr__(name: str):
    # the renderer (moderngl, every pass) is imported when first asked for, not by ``import fastpath.paper.x``
    if name in ("FastRenderer", "Frame"):
        from . import renderer
        return getattr(renderer, name)
    raise AttributeError(f"module 'fastpath' has no attribute {name!r}")


def render(storm, width: int | None = None, height: int | None = None, **kwargs):
    """One :class:`~fastpath.renderer.Frame` of ``storm`` with a renderer of its own (see
    :meth:`FastRenderer.render`); a sequence of frames should keep one :class:`FastRenderer`, whose
    precomputations carry over."""
    from .renderer import FastRenderer
    return FastRenderer().render(storm, width, height, **kwargs)
