"""The fast path's frame as a list of passes over one :class:`FrameContext`, with one precompute cache.

In order (:func:`default_passes`), each one module with one job:

1. :mod:`.table` — the glow table (Eqs. 5–7) or its multiple-scattering variants;
2. :mod:`.cloud_light` — with a cloud: octree, transmittance kernel, cuts and S_j (Eqs. 9–12), plus the sun's
   and the sky's light (:mod:`.sun_sky`) and the cloud's diffusion (:mod:`.diffusion`);
3. :mod:`.view` — the billboards (or impostors) and the glow split at the cloud's depth, with the sky pass
   split the same way; without a cloud the glow alone;
4. :mod:`.strokes` — the channels;
5. :mod:`.ground` — with a ground;
6. :mod:`.sky` — with a sun or a sky (drawn whole when there is no cloud).

Per-storm precomputations live in :class:`PrecomputeCache` (:mod:`.cache`), which has a ``release()``.
"""

from .cache import PrecomputeCache
from .cloud_light import CloudLightPass
from .frame import FrameContext, Pass, ground_end
from .ground import GroundPass
from .sky import SkyPass
from .strokes import StrokesPass
from .table import TablePass
from .view import ViewPass


def default_passes() -> list[Pass]:
    """The passes of a frame, in the order they run."""
    return [TablePass(), CloudLightPass(), ViewPass(), StrokesPass(), GroundPass(), SkyPass()]


__all__ = ["CloudLightPass", "FrameContext", "GroundPass", "Pass", "PrecomputeCache", "SkyPass", "StrokesPass",
           "TablePass", "ViewPass", "default_passes", "ground_end"]
