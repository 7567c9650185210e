"""The reference's physical scene as a Mitsuba 3 XML file with stock plugins and ``.vol`` grids.

For people who want the storm in their own Mitsuba 3: :func:`export_xml` writes
``scene.xml`` and the volume files it references into one folder, using only
plugins that ship with Mitsuba 3 (no Python plugin of this package is needed to
load or render it). It mirrors :func:`groundtruth.mitsuba_scene.scene_dict`
element by element:

* Camera: a ``perspective`` sensor (vertical ``fov``, ``lookat`` frame,
  ``near_clip`` 10⁻⁶ km), ``hdrfilm`` (float32 RGB, box filter), ``independent``
  sampler. Width, height, spp, seed and max_depth are XML ``<default>``
  parameters (``mitsuba -Dspp=1024 scene.xml``, or
  ``mi.load_file(path, spp=1024)``).
* Lights: one ``point`` emitter per point source of the strokes
  (:class:`scene.sources.PointSources`), radiant intensity I_k in W sr⁻¹ per
  channel.
* Air: a ``homogeneous`` medium, σ_t in km⁻¹ (as a [0, 1] RGB times ``scale``)
  and single-scattering albedo; the sensor's medium.
* Cloud: a ``cube`` with a ``null`` BSDF, interior a ``heterogeneous`` medium
  whose ``sigma_t`` (km⁻¹, air and cloud together) and ``albedo`` are
  ``gridvolume`` plugins reading ``sigma_t.vol`` and ``albedo.vol``: the
  grids :func:`groundtruth.volume.medium_grids` builds for the reference,
  sampled at cell centres and trilinearly interpolated by Mitsuba over the box
  [lo, hi] km (``to_world``); exterior the air.
* Bounded atmosphere (when the scene has one): the air is the interior of a
  ``cube`` with a ``null`` BSDF; the sky a ``constant`` emitter of radiance
  L_sky (W km⁻² sr⁻¹), the sun a ``directional`` emitter of irradiance E_s,0
  (W km⁻²).
* Ground (when enabled): a ``rectangle`` with a ``diffuse`` BSDF of the
  ground's albedo.
* Integrator: ``volpath``, ``max_depth`` 2 (single scattering) or −1
  (multiple).

Units are the testbed's: km, km⁻¹, W sr⁻¹; the image is radiance in
W km⁻² sr⁻¹ at the wavelength samples 675, 520, 460 nm stored as R, G, B.
Render it with an ``*_rgb`` variant: a spectral variant would read these
triples as sRGB colours and upsample them to spectra, a different model.

What no stock plugin represents exactly is the phase function. The reference
uses its own ``mixturephase`` (:mod:`groundtruth.phase`), whose lobe weights
differ per wavelength sample: the Rayleigh share w_R(λ) = σ_s,R / σ_s,air of
the air, and in the cloud box the cloud's share w_c(x, λ) = σ_s,c /
(σ_s,c + σ_s,air). Mitsuba's ``blendphase`` takes one scalar weight per
point (a float or a volume evaluated with ``eval_1``; Mitsuba 3 plugin docs,
"Blended phase function"), and ``tabphase`` one table for all channels. The
export uses ``blendphase`` with the channel mean of each weight (for a
two-lobe blend this keeps the channel sum of the phase function exact at every
angle; only its split between channels moves), the cloud's as a one-channel grid
``cloud_weight.vol``. Where the weights do not depend on the channel (air of
Rayleigh only or haze only, no cloud, or a cloud whose HG g equals the
haze's and air without Rayleigh) the phase is a single ``rayleigh`` or ``hg``
or an exact blend, and the XML renders the reference's image (same estimator,
same grids) up to Monte Carlo noise. :attr:`MitsubaExport.approximations`
lists what was approximated, and the same text heads ``scene.xml`` as a
comment; ``python -m experiments export-mitsuba --measure`` measures the resulting
image difference against the reference's own scene (docs/mitsuba-export.md).

An exact alternative with stock plugins, at three times the cost: export with
``channel`` = 0, 1, 2 (675, 520, 460 nm). Each file's blend weights are that
channel's own, so channel c of its image is the reference's channel c (a
stock ``blendphase`` is exact when the weights are one scalar); render the
three and stack their channels c.

The ``.vol`` files are Mitsuba's binary grid format (Mitsuba 3 plugin docs,
"Grid-based volume data source (gridvolume)"): bytes ``VOL``, version 3,
encoding 1 (float32), the x, y, z resolution and channel count as int32, the
bounding box (xmin, ymin, zmin, xmax, ymax, zmax) as float32, then the data
little-endian with x fastest, ``data[((z·ny + y)·nx + x)·C + c]``. The box
written is the grid's in km; ``gridvolume`` ignores it unless
``use_grid_bbox`` is set, so the XML also gives ``to_world`` explicitly.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scene import Storm

from .volume import GRID_TOLERANCE, CloudVolume, converged_cloud, medium_grids

SCATTERING = {"single": 2, "multiple": -1}
"""volpath ``max_depth`` per scattering mode (as in :mod:`groundtruth.mitsuba_scene`)."""

STOCK_PLUGINS = frozenset({
    "scene", "volpath", "perspective", "hdrfilm", "box", "independent", "point", "constant", "directional",
    "homogeneous", "heterogeneous", "gridvolume", "cube", "rectangle", "null", "diffuse",
    "hg", "rayleigh", "blendphase",
})
"""Every plugin type :func:`export_xml` may write: all ship with Mitsuba 3."""

CHANNELS = ("675 nm, R", "520 nm, G", "460 nm, B")
VOL_MAGIC = b"VOL\x03"
VOL_FLOAT32 = 1
PHASE_TOLERANCE = 1e-6
"""Largest channel spread of a lobe weight still written as exact (float32 rounding of the weights)."""


# --------------------------------------------------------------------------------------------- .vol files

def write_vol(path: os.PathLike, data: np.ndarray, lo, hi) -> Path:
    """Write ``data`` ((nz, ny, nx) or (nz, ny, nx, C), C ∈ {1, 3, 6}: the ``mi.VolumeGrid`` layout) as a
    Mitsuba ``.vol`` file with bounding box [lo, hi] (km). Returns the path."""
    a = np.asarray(data, dtype=np.float32)
    if a.ndim == 3:
        a = a[..., None]
    if a.ndim != 4 or a.shape[3] not in (1, 3, 6):
        raise ValueError(f"a volume grid is (nz, ny, nx, C) with C in 1, 3, 6, not {a.shape}")
    nz, ny, nx, c = a.shape
    header = (VOL_MAGIC + np.array([VOL_FLOAT32, nx, ny, nz, c], dtype="<i4").tobytes()
              + np.array([*np.asarray(lo, dtype=np.float64), *np.asarray(hi, dtype=np.float64)], dtype="<f4").tobytes())
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(header)
        f.write(np.ascontiguousarray(a, dtype="<f4").tobytes())
    os.replace(tmp, path)
    return path


def read_vol(path: os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(data (nz, ny, nx, C) float32, lo, hi) of a ``.vol`` file written by :func:`write_vol` (or Mitsuba)."""
    raw = Path(path).read_bytes()
    if raw[:4] != VOL_MAGIC:
        raise ValueError(f"{path}: not a version-3 Mitsuba .vol file (starts {raw[:4]!r})")
    enc, nx, ny, nz, c = np.frombuffer(raw[4:24], dtype="<i4")
    if enc != VOL_FLOAT32:
        raise ValueError(f"{path}: encoding {enc}, only float32 (1) is supported")
    box = np.frombuffer(raw[24:48], dtype="<f4").astype(np.float64)
    data = np.frombuffer(raw[48:], dtype="<f4")
    if data.size != nx * ny * nz * c:
        raise ValueError(f"{path}: {data.size} values for a {nx}x{ny}x{nz}x{c} grid")
    return data.reshape(nz, ny, nx, c).copy(), box[:3], box[3:]


# --------------------------------------------------------------------------------------------- XML helpers

def _f(x) -> str:
    return repr(float(x))


def _v(xs) -> str:
    return ", ".join(_f(x) for x in xs)


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})


def _rgb(parent: ET.Element, name: str, value) -> ET.Element:
    return _sub(parent, "rgb", name=name, value=_v(value))


def _box_transform(parent: ET.Element, centre, scale) -> ET.Element:
    """``to_world`` = translate(centre) · scale(scale) (Mitsuba applies the listed steps in order)."""
    t = _sub(parent, "transform", name="to_world")
    _sub(t, "scale", value=_v(scale))
    _sub(t, "translate", value=_v(centre))
    return t


def _phase(parent: ET.Element, plugin: str, name: str | None = None, **params) -> ET.Element:
    attrs = {"type": plugin} if name is None else {"type": plugin, "name": name}
    p = _sub(parent, "phase", **attrs)
    for k, v in params.items():
        _sub(p, "float", name=k, value=_f(v))
    return p


# --------------------------------------------------------------------------------------------- phase plan

@dataclass
class _Phase:
    """How one medium's phase function is written: a stock plugin tree and what it approximates."""

    kind: str
    """'hg', 'rayleigh' or 'blend'."""
    g: float = 0.0
    weight: float | str = 0.0
    """A blend's weight of ``second`` (a float, or the name of a one-channel grid)."""
    first: "_Phase | None" = None
    second: "_Phase | None" = None
    notes: list[str] = field(default_factory=list)

    def write(self, parent: ET.Element, name: str | None, grids: dict[str, str], to_world) -> None:
        if self.kind == "hg":
            _phase(parent, "hg", name, g=self.g)
        elif self.kind == "rayleigh":
            _phase(parent, "rayleigh", name)
        else:
            p = _phase(parent, "blendphase", name)
            if isinstance(self.weight, str):
                v = _sub(p, "volume", type="gridvolume", name="weight")
                _sub(v, "string", name="filename", value=grids[self.weight])
                _box_transform(v, *to_world)
            else:
                _sub(p, "float", name="weight", value=_f(self.weight))
            # blendphase orders its two lobes by name: weight 0 is phase_0, weight 1 is phase_1
            self.first.write(p, "phase_0", grids, to_world)
            self.second.write(p, "phase_1", grids, to_world)


def _air_phase(w_r: np.ndarray, haze_g: float) -> _Phase:
    """The air's Rayleigh/haze mixture with the per-channel Rayleigh share w_R (3,)."""
    if np.all(w_r >= 1.0):
        return _Phase("rayleigh")
    if np.all(w_r <= 0.0):
        return _Phase("hg", g=haze_g)
    p = _Phase("blend", weight=float(np.mean(w_r)), first=_Phase("hg", g=haze_g), second=_Phase("rayleigh"))
    if np.ptp(w_r) > PHASE_TOLERANCE:
        p.notes.append(f"air phase: the Rayleigh share of air scattering per channel, w_R = "
                       f"({', '.join(f'{x:.4g}' for x in w_r)}) at 675/520/460 nm, is written as its channel mean "
                       f"{np.mean(w_r):.4g} (blendphase of hg g = {haze_g:g} and rayleigh takes one scalar weight)")
    return p


def _cloud_phase(w_r: np.ndarray, haze_g: float, cloud_g: float, w_c: np.ndarray) -> tuple[_Phase, dict]:
    """The cloud box's phase (cloud HG mixed with the air's lobes by the per-channel cloud share
    w_c (nz, ny, nx, 3)) and the one-channel weight grids it needs."""
    if not np.any(w_c > 0.0):
        return _air_phase(w_r, haze_g), {}
    if cloud_g == haze_g:
        # one HG lobe for haze and cloud together; Rayleigh's share is (1 − w_c) w_R per channel
        if np.all(w_r <= 0.0):
            return _Phase("hg", g=cloud_g), {}
        a_r = (1.0 - w_c) * w_r
        p = _Phase("blend", weight="rayleigh_weight", first=_Phase("hg", g=cloud_g), second=_Phase("rayleigh"))
        spread = float(np.max(np.ptp(a_r, axis=-1)))
        if spread > PHASE_TOLERANCE:
            p.notes.append(f"cloud box phase: Rayleigh's share (1 − w_c) w_R per channel is written as its channel "
                           f"mean, a one-channel grid rayleigh_weight.vol (largest channel spread {spread:.3g})")
        return p, {"rayleigh_weight": a_r.mean(axis=-1)}
    air = _air_phase(w_r, haze_g)
    p = _Phase("blend", weight="cloud_weight", first=air, second=_Phase("hg", g=cloud_g))
    spread = float(np.max(np.ptp(w_c, axis=-1)))
    if spread > PHASE_TOLERANCE:
        p.notes.append(f"cloud box phase: the cloud's share of scattering w_c(x, λ) = σ_s,cloud / (σ_s,cloud + σ_s,air) "
                       f"per channel is written as its channel mean, a one-channel grid cloud_weight.vol "
                       f"(largest channel spread {spread:.3g}), in a blendphase of the air phase and hg g = {cloud_g:g}")
    return p, {"cloud_weight": w_c.mean(axis=-1)}


# --------------------------------------------------------------------------------------------- export

@dataclass(frozen=True)
class MitsubaExport:
    """What :func:`export_xml` wrote. ``os.fspath(export)`` is the XML's path."""

    xml: Path
    """``out_dir/scene.xml``."""
    volumes: dict
    """Grid name → ``.vol`` path (sigma_t, albedo and the blend weight grids; empty without a cloud)."""
    approximations: tuple[str, ...]
    """What the stock plugins represent only approximately (empty: the XML is the reference's scene)."""
    volume: CloudVolume | None
    """The sampled cloud the grids were made from (None: a cloud-free scene)."""
    channel: int | None = None
    """None: one file for all channels (channel-mean blend weights); 0, 1, 2: exact for that channel only."""

    @property
    def exact(self) -> bool:
        """No approximation: the file renders the reference's image (a channel export: its channel's)."""
        return not self.approximations

    def __fspath__(self) -> str:
        return str(self.xml)


def _comment(storm: Storm, scattering: str, approximations: list[str], exact: bool, channel: int | None) -> str:
    lines = [
        f"Scene '{storm.scene.name}' (scene hash {storm.hash}) of the lightning testbed, exported for Mitsuba 3",
        "by groundtruth.mitsuba_xml.export_xml: stock plugins only, the cloud as .vol grids beside this file.",
        "Units: km, km^-1, point intensities W sr^-1; the image is radiance W km^-2 sr^-1 at 675/520/460 nm",
        "stored as R/G/B: render with an *_rgb variant, e.g.",
        "    mitsuba -m scalar_rgb -Dspp=1024 scene.xml",
        f"Integrator: volpath, {scattering} scattering (max_depth {SCATTERING[scattering]}).",
    ]
    if channel is not None:
        lines.append(f"Exact for channel {channel} ({CHANNELS[channel]}) ONLY: the phase blend weights are that "
                     "channel's own;")
        lines.append(f"use only channel {channel} of the image, and the files of the other channels for theirs.")
    elif exact:
        lines.append("Exact: every element is the testbed reference's own (groundtruth.mitsuba_scene), same grids.")
    else:
        lines.append("Approximated (the testbed reference's per-channel mixturephase has no stock equivalent):")
        lines += [f"  * {a}" for a in approximations]
        lines.append("Everything else is exact. The image difference this makes is measured in")
        lines.append("docs/mitsuba-export.md of the testbed.")
    text = "\n  ".join(lines).replace("--", "- -")
    return f"<!--\n  {text}\n-->\n"


def _air_medium(root: ET.Element, air, channel: int | None) -> tuple[np.ndarray, list[str]]:
    """The uniform air: σ_t (km⁻¹) as an RGB in [0, 1] times a scale, as the reference writes it, its albedo
    and phase. Returns the Rayleigh share w_R per channel and what its phase approximates."""
    sigma_t = np.asarray(air.sigma_t, dtype=np.float64)
    albedo = np.divide(air.sigma_s, sigma_t, out=np.zeros(3), where=sigma_t > 0)
    scale = float(max(sigma_t.max(), 1e-30))
    w_r = np.asarray(air.rayleigh_fraction, dtype=np.float64)
    if channel is not None:  # one channel's weights for all three: exact for that channel
        w_r = np.full(3, w_r[channel])
    air_phase = _air_phase(w_r, float(air.haze_g))
    m = _sub(root, "medium", type="homogeneous", id="air")
    _rgb(m, "sigma_t", sigma_t / scale)
    _sub(m, "float", name="scale", value=_f(scale))
    _rgb(m, "albedo", albedo)
    air_phase.write(m, None, {}, None)
    return w_r, list(air_phase.notes)


def _cloud_medium(root: ET.Element, storm: Storm, volume: CloudVolume, w_r: np.ndarray, channel: int | None,
                  out: Path) -> tuple[dict[str, Path], list[str], str]:
    """The metaball cloud: a heterogeneous medium of ``.vol`` grids (σ_t km⁻¹ of air and cloud, albedo, the
    phase blend's weights) inside a null-BSDF cube. Returns the volume files, what the phase approximates and
    the medium the eye starts in."""
    grids = medium_grids(storm, volume)
    lo, hi = np.asarray(volume.lo, dtype=np.float64), np.asarray(volume.hi, dtype=np.float64)
    grid_tw = (lo, hi - lo)  # unit cube → [lo, hi]
    w_c = grids["cloud_weight"].astype(np.float64)
    if channel is not None:
        w_c = np.repeat(w_c[..., channel:channel + 1], 3, axis=-1)
    cloud_phase, weights = _cloud_phase(w_r, float(storm.air.haze_g), float(storm.cloud.g), w_c)
    files = {"sigma_t": grids["sigma_t"], "albedo": grids["albedo"], **weights}
    volumes = {name: write_vol(out / f"{name}.vol", data, lo, hi) for name, data in files.items()}
    cm = _sub(root, "medium", type="heterogeneous", id="cloudmedium")
    for name in ("sigma_t", "albedo"):
        v = _sub(cm, "volume", type="gridvolume", name=name)
        _sub(v, "string", name="filename", value=f"{name}.vol")
        _box_transform(v, *grid_tw)
    _sub(cm, "float", name="scale", value="1.0")
    cloud_phase.write(cm, None, {k: f"{k}.vol" for k in weights}, grid_tw)
    box = _sub(root, "shape", type="cube", id="cloudbox")
    _box_transform(box, (lo + hi) / 2, (hi - lo) / 2)  # the cube spans [−1, 1]³
    _sub(box, "bsdf", type="null")
    _sub(box, "ref", name="interior", id="cloudmedium")
    _sub(box, "ref", name="exterior", id="air")
    eye = np.asarray(storm.scene.camera.position, dtype=np.float64)
    inside = bool(np.all(eye > lo) and np.all(eye < hi))
    return volumes, list(cloud_phase.notes), "cloudmedium" if inside else "air"


def _ground(root: ET.Element, g) -> None:
    """The Lambertian ground: a rectangle ([−1, 1]² at z = 0, normal +z, the air's side) with a diffuse BSDF."""
    shp = _sub(root, "shape", type="rectangle", id="ground")
    _box_transform(shp, (0.0, 0.0, g.height), (g.extent, g.extent, 1.0))
    bsdf = _sub(shp, "bsdf", type="diffuse")
    _rgb(bsdf, "reflectance", g.albedo)
    _sub(shp, "ref", name="exterior", id="air")


def _atmosphere(root: ET.Element, s) -> None:
    """The bounded air (a null-BSDF cube around it), the sky beyond it (a constant emitter, W km⁻² sr⁻¹) and the
    sun (a directional emitter, W km⁻²)."""
    a = s.atmosphere
    lo, hi = (np.asarray(v, dtype=np.float64) for v in a.box())
    shp = _sub(root, "shape", type="cube", id="airbox")
    _box_transform(shp, (lo + hi) / 2, (hi - lo) / 2)
    _sub(shp, "bsdf", type="null")
    _sub(shp, "ref", name="interior", id="air")
    if max(a.sky_radiance) > 0.0:
        sky = _sub(root, "emitter", type="constant", id="sky")
        _rgb(sky, "radiance", a.sky_radiance)
    if s.sun.enabled:
        sun = _sub(root, "emitter", type="directional", id="sun")
        _sub(sun, "vector", name="direction", value=_v([-x for x in s.sun.direction()]))  # light travels −ω_s
        _rgb(sun, "irradiance", s.sun.irradiance)


def _sensor(root: ET.Element, cam, medium: str) -> None:
    """The pinhole camera: a perspective sensor (vertical fov), a float32 RGB film, an independent sampler."""
    sen = _sub(root, "sensor", type="perspective", id="camera")
    _sub(sen, "float", name="fov", value=_f(cam.fov_deg))
    _sub(sen, "string", name="fov_axis", value="y")
    # rays start at the eye: Mitsuba's default near_clip 0.01 (10 m here) would skip that much attenuation
    _sub(sen, "float", name="near_clip", value="1e-06")
    _sub(sen, "float", name="far_clip", value="10000000.0")
    t = _sub(sen, "transform", name="to_world")
    _sub(t, "lookat", origin=_v(cam.position), target=_v(cam.look_at), up=_v(cam.up))
    _sub(sen, "ref", name="medium", id=medium)
    film = _sub(sen, "film", type="hdrfilm")
    _sub(film, "integer", name="width", value="$resx")
    _sub(film, "integer", name="height", value="$resy")
    _sub(film, "string", name="pixel_format", value="rgb")
    _sub(film, "string", name="component_format", value="float32")
    _sub(film, "rfilter", type="box")
    smp = _sub(sen, "sampler", type="independent")
    _sub(smp, "integer", name="sample_count", value="$spp")
    _sub(smp, "integer", name="seed", value="$seed")


def export_xml(storm: Storm, out_dir: os.PathLike, *, scattering: str = "multiple", width: int | None = None,
               height: int | None = None, spp: int = 64, seed: int = 0, volume: CloudVolume | None = None,
               grid_tolerance: float = GRID_TOLERANCE, channel: int | None = None) -> MitsubaExport:
    """Write ``out_dir/scene.xml`` and its ``.vol`` grids: the storm's physical scene as the reference sees it.

    ``scattering``: 'single' (volpath max_depth 2) or 'multiple' (−1). ``width``, ``height`` (pixels; default
    the scene camera's), ``spp`` and ``seed`` become the XML's default parameters. ``volume``: the sampled cloud
    to export (default: the reference's own, :func:`groundtruth.volume.converged_cloud` at ``grid_tolerance``,
    when the storm has metaballs). Returns a :class:`MitsubaExport`, whose ``approximations`` say what the
    stock plugins could not represent exactly (the per-channel phase mixture, see the module docstring); the
    same text heads the XML as a comment. ``channel`` (0, 1, 2): write the blend weights of that wavelength
    sample instead of the channel means, so that the file is exact for that channel only (render the three
    and stack their channels). Needs no Mitsuba variant: it only writes files."""
    if scattering not in SCATTERING:
        raise ValueError(f"scattering must be one of {tuple(SCATTERING)}, not {scattering!r}")
    if channel not in (None, 0, 1, 2):
        raise ValueError(f"channel must be None, 0, 1 or 2, not {channel!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = storm.scene
    cam = s.camera
    air = storm.air
    if volume is None and storm.n_metaballs:
        volume = converged_cloud(storm, grid_tolerance)[0]

    root = ET.Element("scene", version="3.0.0")
    for name, value in (("spp", int(spp)), ("resx", int(width or cam.width)), ("resy", int(height or cam.height)),
                        ("max_depth", SCATTERING[scattering]), ("seed", int(seed))):
        _sub(root, "default", name=name, value=value)
    integ = _sub(root, "integrator", type="volpath")
    _sub(integ, "integer", name="max_depth", value="$max_depth")
    w_r, notes = _air_medium(root, air, channel)
    volumes, sensor_medium = {}, "air"
    if volume is not None:
        volumes, cloud_notes, sensor_medium = _cloud_medium(root, storm, volume, w_r, channel, out)
        notes += [n for n in cloud_notes if n not in notes]
    if s.ground.enabled:
        _ground(root, s.ground)
    if s.atmosphere.bounded:
        _atmosphere(root, s)
    _sensor(root, cam, sensor_medium)
    for k, (p, i) in enumerate(zip(storm.sources.position, storm.sources.intensity)):
        e = _sub(root, "emitter", type="point", id=f"light{k:05d}")
        _sub(e, "point", name="position", value=_v(p))
        _rgb(e, "intensity", i)

    ET.indent(root, space="    ")
    xml_path = out / "scene.xml"
    tmp = xml_path.with_name(xml_path.name + ".tmp")
    tmp.write_text('<?xml version="1.0" encoding="utf-8"?>\n' + _comment(storm, scattering, notes, not notes, channel)
                   + ET.tostring(root, encoding="unicode") + "\n", encoding="utf-8")
    os.replace(tmp, xml_path)
    return MitsubaExport(xml=xml_path, volumes=volumes, approximations=tuple(notes), volume=volume, channel=channel)


def plugin_types(xml_path: os.PathLike) -> set[str]:
    """Every ``type=`` in an XML scene (to check it against :data:`STOCK_PLUGINS`)."""
    return {el.get("type") for el in ET.parse(xml_path).iter() if el.get("type") is not None} | {"scene"}


# --------------------------------------------------------------------------------------------- measuring

def render_xml_moments(xml_path: os.PathLike, scattering: str, spp: int, seed: int, **params):
    """(mean, second moment) images (H, W, 3) of the exported scene, ``spp`` samples per pixel.

    The XML is loaded as written (``mi.load_file``; ``params`` override its defaults) and rendered by a
    ``volpath`` of the ``scattering``'s max_depth, as in the file, wrapped in the testbed's ``channelmoments``
    AOV integrator, which adds the per-pixel second moment without changing the estimate (the tests check
    that the file's own integrator gives the same image). The file's sampler ``seed`` and this ``seed`` both enter
    Mitsuba's random stream: a render paired with the reference's scene dict needs the same two seeds in
    both. Needs :func:`groundtruth.backend.use_variant` first (it registers ``channelmoments``)."""
    import mitsuba as mi

    scene = mi.load_file(str(xml_path), **{k: str(v) for k, v in params.items()})
    integ = mi.load_dict({"type": "channelmoments", "nested": {"type": "volpath", "max_depth": SCATTERING[scattering]}})
    img = np.asarray(mi.render(scene, spp=spp, seed=seed, integrator=integ), dtype=np.float64)
    return img[..., 3:6], img[..., 6:9]


def _mean_rel(r: np.ndarray, t: np.ndarray, floor: float) -> np.ndarray:
    rl = r.mean(axis=-1)
    return np.abs(t.mean(axis=-1) - rl) / np.maximum(rl, floor * rl.max())


def compare_to_reference(storm: Storm, out_dir: os.PathLike, *, scattering: str = "single", width: int = 32,
                         height: int = 24, spp: int = 256, passes: int = 16, seed: int = 0,
                         volume: CloudVolume | None = None, floor: float = 1e-3, channel: int | None = None) -> dict:
    """Render the exported XML and the reference's own scene dict (:func:`groundtruth.mitsuba_scene.storm_scene_dict`,
    with its exact ``mixturephase``) on the same cloud grid, ``passes`` passes of ``spp / passes`` samples, pass
    p with seed ``seed · 1000 + p`` in both (paired: their noise is correlated, so the difference is measured
    more precisely than either image).

    Returns, as a JSON-ready dict: ``sum_ratio`` Σ XML / Σ dict over pixels and channels, with ``sum_ratio_se``,
    its standard error from the spread of the paired per-pass sums, and ``sum_ratio_z`` = |ratio − 1| / se;
    ``channel_ratio`` and ``channel_ratio_se`` the same per channel; ``global_z`` the unpaired z of the image sums from the per-pixel variances
    (conservative for paired renders); ``mean_rel_diff``, the mean over pixels of |x − d| / max(d, floor · max d)
    of the channel-averaged images (as :func:`experiments.metrics.mean_rel_error`), and ``mean_rel_diff_noise``,
    what that statistic is expected to be from the paired difference's noise alone. ``channel``: export that
    channel's exact file (:func:`export_xml`) and compare that channel only. Needs a Mitsuba variant."""
    import mitsuba as mi

    from .mitsuba_scene import render_moments, storm_scene_dict
    if spp % passes:
        raise ValueError(f"spp = {spp} must be a multiple of passes = {passes}")
    if volume is None and storm.n_metaballs:
        volume = converged_cloud(storm)[0]
    per = spp // passes
    exp = export_xml(storm, out_dir, scattering=scattering, width=width, height=height, spp=per, seed=seed,
                     volume=volume, channel=channel)
    ref = mi.load_dict(storm_scene_dict(storm, volume, scattering=scattering, spp=per, width=width, height=height,
                                        seed=seed))
    xs, ds, x2, d2 = [], [], [], []
    for p in range(passes):
        sp = seed * 1000 + p
        a, a2 = render_xml_moments(exp.xml, scattering, per, sp)
        b, b2 = render_moments(ref, per, sp)
        if channel is not None:
            a, a2, b, b2 = (v[..., channel:channel + 1] for v in (a, a2, b, b2))
        xs.append(a), ds.append(b), x2.append(a2), d2.append(b2)
    xs, ds = np.array(xs), np.array(ds)
    x, d = xs.mean(axis=0), ds.mean(axis=0)
    n = per * passes
    var_x = np.maximum(np.mean(x2, axis=0) - x * x, 0.0) / max(n - 1, 1)
    var_d = np.maximum(np.mean(d2, axis=0) - d * d, 0.0) / max(n - 1, 1)
    def paired_ratio(sx, sd):
        """Σ x / Σ d of paired per-pass sums and its standard error (delta method)."""
        r = float(sx.mean() / sd.mean())
        return r, float(np.std(sx - r * sd, ddof=1) / np.sqrt(passes) / sd.mean()) if passes > 1 else float("nan")

    ratio, se = paired_ratio(xs.sum(axis=(1, 2, 3)), ds.sum(axis=(1, 2, 3)))
    per_channel = [paired_ratio(xs[..., c].sum(axis=(1, 2)), ds[..., c].sum(axis=(1, 2))) for c in range(xs.shape[-1])]
    # the paired per-pixel difference's standard error, from the pass spread, gives the noise-only expectation
    diff = (xs - ds).mean(axis=-1)
    se_pix = np.std(diff, axis=0, ddof=1) / np.sqrt(passes) if passes > 1 else np.full(diff.shape[1:], np.nan)
    dl = d.mean(axis=-1)
    denom = np.maximum(dl, floor * dl.max())
    return {
        "scene": storm.scene.name, "scattering": scattering, "width": width, "height": height, "spp": n,
        "passes": passes, "seed": seed, "channel": channel, "exact": exp.exact, "approximations": list(exp.approximations),
        "grid_shape": list(volume.rho.shape) if volume is not None else None,
        "sum_xml": float(x.sum()), "sum_dict": float(d.sum()),
        "sum_ratio": ratio, "sum_ratio_se": se, "sum_ratio_z": abs(ratio - 1.0) / se if se > 0 else float("inf"),
        "channel_ratio": [r for r, _ in per_channel], "channel_ratio_se": [e for _, e in per_channel],
        "global_z": float(abs(x.sum() - d.sum()) / np.sqrt(max(var_x.sum() + var_d.sum(), 1e-300))),
        "mean_rel_diff": float(_mean_rel(d, x, floor).mean()),
        "mean_rel_diff_noise": float(np.mean(np.sqrt(2.0 / np.pi) * se_pix / denom)),
        "variant": mi.variant(),
    }
