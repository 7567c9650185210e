"""One style for every figure: fonts of at least 8 pt, a vector PDF and a 2× PNG, labelled colour bars, a caption
line per panel, and the tone-mapping policy.

The tone-mapping policy (what a reader can trust when comparing panels):

* one exposure per row, taken from that row's reference (:func:`row_exposure`) and applied to every
  panel of the row, so equal radiance looks equal across panels;
* wherever a panel would clip at that exposure (:func:`clips`: more than :data:`CLIP_SHARE` of its pixels
  above display white), a second view of it, auto-exposed on its own 99th percentile, with its exposure
  written beside it;
* the exposure in the caption (:func:`exposure_label`): the factor that maps radiance (W km⁻² sr⁻¹) to
  display white.

Images are (H, W, 3) radiance in the scene's sample space (R, G, B at 675/520/460 nm), shown through
:func:`scene.colour_space.to_display` (linear sRGB, clipped, sRGB transfer).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from scene.atomic import write_via
from scene.colour_space import to_display

FONT_PT = 8
"""The smallest font of any figure, pt (titles are one point larger)."""
PNG_DPI = 200
"""The PNG's resolution: twice the 100 dpi at which a figure's inches are laid out."""
CLIP_SHARE = 0.02
"""A panel clips when more than this share of its pixels exceed display white at the row's exposure."""

RC = {"font.size": FONT_PT, "axes.titlesize": FONT_PT + 1, "axes.labelsize": FONT_PT,
      "xtick.labelsize": FONT_PT, "ytick.labelsize": FONT_PT, "legend.fontsize": FONT_PT,
      "figure.titlesize": FONT_PT + 2, "pdf.fonttype": 42, "savefig.bbox": "tight"}
"""Matplotlib settings of every figure (TrueType fonts embedded in the PDF)."""


@contextlib.contextmanager
def style():
    """Matplotlib (Agg) under :data:`RC`; yields ``pyplot``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    with matplotlib.rc_context(RC):
        yield plt


def save(fig, stem: Path) -> list[Path]:
    """Write ``stem``.pdf (vector) and ``stem``.png (:data:`PNG_DPI`), each atomically; returns both paths."""
    pdf, png = stem.with_suffix(".pdf"), stem.with_suffix(".png")
    write_via(pdf, lambda p: fig.savefig(p, format="pdf"))
    write_via(png, lambda p: fig.savefig(p, format="png", dpi=PNG_DPI))
    return [pdf, png]


def auto_exposure(image: np.ndarray) -> float:
    """1 / the 99th percentile of the image's channel mean (1 for a black image)."""
    p = float(np.percentile(np.asarray(image).mean(axis=-1), 99))
    return 1.0 / p if p > 0 else 1.0


def row_exposure(reference: np.ndarray) -> float:
    """The exposure of a figure row: the reference's :func:`auto_exposure`."""
    return auto_exposure(reference)


def clips(image: np.ndarray, exposure: float) -> bool:
    """Whether more than :data:`CLIP_SHARE` of the pixels' channel means exceed display white at ``exposure``
    (the measure :func:`auto_exposure` sets 1 % of them above)."""
    return float(np.mean(np.asarray(image).mean(axis=-1) * exposure > 1.0)) > CLIP_SHARE


def exposure_label(exposure: float) -> str:
    """The exposure as a caption states it: display white is radiance 1 / exposure, W km⁻² sr⁻¹."""
    return f"white = {1.0 / exposure:.3g} W km⁻² sr⁻¹"


def show(ax, image: np.ndarray, exposure: float, title: str, caption: str | None = None) -> None:
    """An image panel: the display image at ``exposure``, a title and a caption line under it, no ticks."""
    ax.imshow(to_display(image, exposure), interpolation="nearest")
    ax.set_title(title)
    if caption:
        ax.set_xlabel(caption, fontsize=FONT_PT, labelpad=2)
    ax.set_xticks([])
    ax.set_yticks([])


def colourbar(fig, im, ax, label: str) -> None:
    """A colour bar beside ``ax`` with its quantity and units."""
    cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    cb.set_label(label, fontsize=FONT_PT)
    cb.ax.tick_params(labelsize=FONT_PT)


def caption(renderer: str, model: str | None = None, spp: int | None = None, resolution=None,
            seconds: float | None = None, error: str | None = None) -> str:
    """One caption line: renderer, model, spp, resolution, time and the error against a named reference."""
    parts = [renderer]
    if model:
        parts.append(model)
    if spp:
        parts.append(f"{spp} spp")
    if resolution:
        parts.append(f"{resolution[0]}×{resolution[1]}")
    if seconds is not None:
        parts.append(f"{seconds:.3g} s")
    if error:
        parts.append(error)
    return ", ".join(parts)
