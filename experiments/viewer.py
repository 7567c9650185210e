"""A self-contained HDR comparison page per figure row: flip between the renderers' images and an error map,
an exposure slider, zoom.

The page holds the row's radiance images as float32 (base64, row-major (H, W, 3), W km⁻² sr⁻¹ in the
scene's sample space) and tone-maps them in the browser exactly as :func:`scene.colour_space.to_display`
does: exposure, the sample-space → linear-sRGB matrix, clip, the sRGB transfer. The error map is the
relative difference (test − reference) / reference of the channel means against the chosen reference,
blue (−1) through white to red (+1). No network, no external files: it opens from ``file://``.

``window.viewer`` is the page's state and controls (used by the browser test, tests/experiments/test_viewer.py):
``images`` (names), ``decoded`` (how many decoded), ``show(name)``, ``setStops(s)``, ``setZoom(z)``,
``setError(on)``, ``pixelSum()`` (the canvas's RGB sum, to see that a control changed what is drawn).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from scene.atomic import write_text
from scene.colour_space import samples_to_srgb_matrix

MAX_PIXELS = 360 * 240
"""The largest image a page embeds, pixels: a page holds its images inline (12 bytes a pixel, base64), so a
larger row is box-filtered by an integer factor first (:func:`fit`), which the page's title says."""


def fit(images: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], int]:
    """(the images box-filtered by the smallest integer factor f that brings them to :data:`MAX_PIXELS`, f)."""
    h, w = next(iter(images.values())).shape[:2]
    f = 1
    while (h // f) * (w // f) > MAX_PIXELS:
        f += 1
    if f == 1:
        return images, 1
    H, W = h // f, w // f
    return {k: np.asarray(v)[:H * f, :W * f].reshape(H, f, W, f, 3).mean(axis=(1, 3)) for k, v in images.items()}, f

_JS = r"""
const V = window.viewer = {images: Object.keys(DATA.images), decoded: 0, current: null, stops: 0, zoom: 4,
                           error: false};
const M = DATA.matrix, W = DATA.width, H = DATA.height;
const floats = {};
for (const [name, b64] of Object.entries(DATA.images)) {
  const bin = atob(b64), buf = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) buf[i] = bin.charCodeAt(i);
  floats[name] = new Float32Array(buf.buffer);
  if (floats[name].length !== W * H * 3) throw new Error(`image ${name}: ${floats[name].length} floats`);
  V.decoded++;
}
const canvas = document.getElementById('view'), ctx = canvas.getContext('2d');
canvas.width = W; canvas.height = H;
function srgb(c) { c = Math.min(Math.max(c, 0), 1); return c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055; }
function draw() {
  const img = ctx.createImageData(W, H), a = floats[V.current], e = DATA.exposure * Math.pow(2, V.stops);
  const ref = floats[document.getElementById('ref').value];
  for (let p = 0; p < W * H; p++) {
    let r, g, b;
    if (V.error) {
      const t = (a[3*p] + a[3*p+1] + a[3*p+2]) / 3, s = (ref[3*p] + ref[3*p+1] + ref[3*p+2]) / 3;
      const d = Math.max(-1, Math.min(1, s > 0 ? (t - s) / s : 0));
      r = d > 0 ? 1 : 1 + d; g = 1 - Math.abs(d); b = d < 0 ? 1 : 1 - d;
    } else {
      const x = a[3*p] * e, y = a[3*p+1] * e, z = a[3*p+2] * e;
      r = srgb(M[0][0]*x + M[0][1]*y + M[0][2]*z); g = srgb(M[1][0]*x + M[1][1]*y + M[1][2]*z);
      b = srgb(M[2][0]*x + M[2][1]*y + M[2][2]*z);
    }
    img.data[4*p] = Math.round(255 * r); img.data[4*p+1] = Math.round(255 * g);
    img.data[4*p+2] = Math.round(255 * b); img.data[4*p+3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  canvas.style.width = (W * V.zoom) + 'px'; canvas.style.height = (H * V.zoom) + 'px';
  document.getElementById('label').textContent = (V.error ? 'error map of ' : '') + DATA.captions[V.current] +
    (V.error ? ` against ${DATA.labels[document.getElementById('ref').value]}` :
     `, white = ${(1 / e).toPrecision(3)} W km⁻² sr⁻¹ (${V.stops >= 0 ? '+' : ''}${V.stops} stops)`);
}
V.show = name => { V.current = name; document.querySelectorAll('.flip').forEach(b => b.classList.toggle('on', b.dataset.name === name)); draw(); };
V.setStops = s => { V.stops = Number(s); document.getElementById('stops').value = s; draw(); };
V.setZoom = z => { V.zoom = Number(z); document.getElementById('zoom').value = z; draw(); };
V.setError = on => { V.error = !!on; document.getElementById('error').checked = V.error; draw(); };
V.pixelSum = () => { const d = ctx.getImageData(0, 0, W, H).data; let s = 0; for (let i = 0; i < d.length; i += 4) s += d[i] + d[i+1] + d[i+2]; return s; };
const bar = document.getElementById('flips');
for (const name of V.images) {
  const b = document.createElement('button'); b.className = 'flip'; b.dataset.name = name;
  b.textContent = DATA.labels[name]; b.onclick = () => V.show(name); bar.appendChild(b);
  const o = document.createElement('option'); o.value = name; o.textContent = DATA.labels[name];
  document.getElementById('ref').appendChild(o);
}
document.getElementById('ref').value = DATA.reference;
document.getElementById('stops').oninput = e => V.setStops(e.target.value);
document.getElementById('zoom').oninput = e => V.setZoom(e.target.value);
document.getElementById('error').onchange = e => V.setError(e.target.checked);
document.getElementById('ref').onchange = () => draw();
document.addEventListener('keydown', e => { const i = V.images.indexOf(V.current);
  if (e.key === 'ArrowRight') V.show(V.images[(i + 1) % V.images.length]);
  if (e.key === 'ArrowLeft') V.show(V.images[(i + V.images.length - 1) % V.images.length]);
  if (e.key === 'e') V.setError(!V.error); });
V.show(V.images[0]);
"""

_CSS = """body{font:14px system-ui,sans-serif;margin:1em;background:#222;color:#eee}button.flip{margin:0 .3em .3em 0;
background:#444;color:#eee;border:1px solid #666;padding:.3em .6em}button.flip.on{background:#eee;color:#111}
#wrap{overflow:auto;max-width:100%;max-height:80vh;border:1px solid #555}canvas{image-rendering:pixelated;
display:block}label{margin-right:1em}"""


def page(title: str, images: dict[str, np.ndarray], labels: dict[str, str], exposure: float, reference: str,
         captions: dict[str, str] | None = None) -> str:
    """The HTML of one comparison page: ``images`` (name → (H, W, 3) radiance, all one size), their short
    ``labels`` (the flip buttons) and ``captions`` (the line under them; default the labels), the row's
    ``exposure`` (radiance → display white) and the default ``reference`` of the error map."""
    shapes = {np.asarray(im).shape for im in images.values()}
    if len(shapes) != 1:
        raise ValueError(f"images: all must have one shape, not {sorted(shapes)}")
    h, w, c = shapes.pop()
    if c != 3 or h * w > MAX_PIXELS:
        raise ValueError(f"images: must be (H, W, 3) with at most {MAX_PIXELS} pixels, not {(h, w, c)}")
    if reference not in images:
        raise ValueError(f"reference = {reference!r}: must be one of {sorted(images)}")
    data = {"width": w, "height": h, "exposure": float(exposure), "reference": reference,
            "matrix": samples_to_srgb_matrix().tolist(), "labels": labels,
            "captions": {k: (captions or {}).get(k, labels.get(k, k)) for k in images},
            "images": {k: base64.b64encode(np.ascontiguousarray(v, dtype="<f4").tobytes()).decode()
                       for k, v in images.items()}}
    t = html.escape(title)
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{t}</title><style>{_CSS}</style></head><body>"
            f"<h1 style='font-size:1.2em'>{t}</h1><div id='flips'></div>"
            "<p><label>exposure <input id='stops' type='range' min='-8' max='8' step='0.5' value='0'></label>"
            "<label>zoom <input id='zoom' type='range' min='1' max='16' step='1' value='4'></label>"
            "<label><input id='error' type='checkbox'> error map against <select id='ref'></select></label>"
            "<span style='color:#aaa'>← → flip, e: error map</span></p><p id='label'></p>"
            "<div id='wrap'><canvas id='view'></canvas></div>"
            f"<script>const DATA = {json.dumps(data)};{_JS}</script></body></html>")


def write_row_viewer(path: Path, title: str, images: dict[str, np.ndarray], labels: dict[str, str],
                     exposure: float, reference: str, captions: dict[str, str] | None = None) -> Path:
    """Write :func:`page` to ``path`` atomically, the images first :func:`fit` to the page."""
    images, f = fit(images)
    if f > 1:
        title += f" (each image box-filtered {f}×{f} for this page)"
    return write_text(path, page(title, images, labels, exposure, reference, captions))


def check(path: Path, screenshot: Path | None = None) -> dict:
    """Open the page in headless Chromium (:mod:`experiments.browser`) and work its controls: every image
    decodes, each flip shows its image, the exposure slider and the error map change what is drawn, zoom
    scales the canvas. Returns what it saw, with the page's console errors; ``screenshot``: a PNG of it."""
    from .browser import Page
    with Page(Path(path).resolve().as_uri()) as pg:
        names = pg.evaluate("viewer.images")
        out = {"page": str(path), "images": names, "decoded": pg.evaluate("viewer.decoded")}
        flips = []
        for i, n in enumerate(names):
            pg.evaluate(f"document.querySelectorAll('button.flip')[{i}].click()")
            flips.append(pg.evaluate("viewer.current") == n)
        out["flips_work"] = all(flips)
        base = pg.evaluate("viewer.pixelSum()")
        pg.evaluate("viewer.setStops(2)")
        out["exposure_changes_image"] = pg.evaluate("viewer.pixelSum()") != base
        pg.evaluate("viewer.setStops(0)")
        pg.evaluate("document.getElementById('error').click()")
        out["error_map_changes_image"] = pg.evaluate("viewer.error") and pg.evaluate("viewer.pixelSum()") != base
        pg.evaluate("document.getElementById('error').click()")
        w0 = pg.evaluate("document.getElementById('view').getBoundingClientRect().width")
        pg.evaluate("viewer.setZoom(8)")
        out["zoom_scales_canvas"] = pg.evaluate("document.getElementById('view').getBoundingClientRect().width") == 2 * w0
        pg.evaluate("viewer.setZoom(4)")
        pg.evaluate("viewer.show(viewer.images[0])")
        if screenshot is not None:
            pg.screenshot(screenshot)
            out["screenshot"] = str(screenshot)
        out["console_errors"] = list(pg.errors)
    out["ok"] = (out["decoded"] == len(names) > 0 and out["flips_work"] and out["exposure_changes_image"]
                 and out["error_map_changes_image"] and out["zoom_scales_canvas"] and not out["console_errors"])
    return out
