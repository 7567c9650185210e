"""The scene description: frozen dataclasses, one per part of a storm.

Units everywhere: lengths in km, extinction and scattering coefficients in
km⁻¹, angles in degrees where the field name says ``_deg``, radiant intensity
of a point source in W sr⁻¹, linear radiant intensity of a lightning channel in
W sr⁻¹ km⁻¹. Rendered images are radiance in W km⁻² sr⁻¹ per wavelength sample
(675, 520, 460 nm; see :mod:`scene.optics`).

World frame: right-handed, z up, the ground at z = 0.

Every dataclass validates itself in ``__post_init__`` and raises
:class:`scene.errors.SceneError` with the field name, the value and the allowed
range; :mod:`scene.tomlio` prefixes the path (``strokes[0].ratio``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from . import validate as V
from .errors import SceneError
from .settings import MAX_REFERENCE_SEED, MAX_SPP, FastpathSettings, ReferenceSettings  # noqa: F401 (re-exported)

Vec3 = tuple[float, float, float]

MAX_PIXELS = 16384
"""Largest image side, pixels (the GL limit of the fast path's framebuffers)."""


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class CameraSpec:
    """A pinhole camera. Ray convention: see :mod:`scene.camera`."""

    position: Vec3 = (0.0, -12.0, 1.0)
    """Eye position, km, world frame."""
    look_at: Vec3 = (0.0, 0.0, 3.0)
    """A point the optical axis passes through, km; must differ from ``position``."""
    up: Vec3 = (0.0, 0.0, 1.0)
    """Up hint; must not be parallel to the viewing direction."""
    fov_deg: float = 45.0
    """Vertical field of view, degrees, in (0, 180)."""
    width: int = 720
    """Image width in pixels, in [1, MAX_PIXELS = 16384]."""
    height: int = 480
    """Image height in pixels, in [1, MAX_PIXELS = 16384]."""

    def __post_init__(self):
        _set(self, "position", V.vec("position", self.position))
        _set(self, "look_at", V.vec("look_at", self.look_at))
        _set(self, "up", V.nonzero_vec("up", self.up))
        V.in_range("fov_deg", self.fov_deg, 0.0, 180.0, lo_open=True, hi_open=True)
        V.positive_int("width", self.width, 1, MAX_PIXELS)
        V.positive_int("height", self.height, 1, MAX_PIXELS)
        d = [a - b for a, b in zip(self.look_at, self.position)]
        n = math.sqrt(sum(x * x for x in d))
        if n < 1e-9:
            raise SceneError("look_at", self.look_at, "must differ from camera.position")
        u = self.up
        nu = math.sqrt(sum(x * x for x in u))
        cross = (d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0])
        if math.sqrt(sum(x * x for x in cross)) < 1e-6 * n * nu:
            raise SceneError("up", self.up, "must not be parallel to look_at - position")


@dataclass(frozen=True)
class AirSpec:
    """Uniform air: Rayleigh molecules plus an aerosol (haze) component.

    σ_t,air(λ) = ρ_a (β_R(λ) + β_M(λ)) and σ_s,air(λ) = ρ_a (β_R(λ) + ω_M β_M(λ)),
    with β_R the standard-air Rayleigh coefficient and
    β_M(λ) = β_M,550 (λ / 550 nm)^(−α) (Ångström's law); see
    :mod:`scene.optics`. In the paper's notation (Eq. 1) ρ_a F_λ is
    σ_s,air(λ) p_air(λ, cos α) and ρ_a κ_a is σ_t,air(λ).
    """

    density: float = 1.0
    """ρ_a: particle number density relative to sea-level standard air, in [0, 100]."""
    rayleigh: bool = True
    """Include molecular (Rayleigh) scattering."""
    haze_beta_550: float = 0.3
    """β_M,550: aerosol extinction at 550 nm for ρ_a = 1, km⁻¹, in [0, 100]."""
    haze_angstrom: float = 1.0
    """α: Ångström exponent of the aerosol extinction, in [0, 4]."""
    haze_albedo: float = 0.9
    """ω_M: aerosol single-scattering albedo, in [0, 1]."""
    haze_g: float = 0.7
    """Henyey–Greenstein asymmetry of the aerosol phase function, in (−1, 1)."""

    def __post_init__(self):
        V.in_range("density", self.density, 0.0, 100.0)
        if not isinstance(self.rayleigh, bool):
            raise SceneError("rayleigh", self.rayleigh, "must be true or false")
        V.in_range("haze_beta_550", self.haze_beta_550, 0.0, 100.0)
        V.in_range("haze_angstrom", self.haze_angstrom, 0.0, 4.0)
        V.in_range("haze_albedo", self.haze_albedo, 0.0, 1.0)
        V.in_range("haze_g", self.haze_g, -1.0, 1.0, lo_open=True, hi_open=True)


@dataclass(frozen=True)
class GroundSpec:
    """An opaque Lambertian ground: the square z = ``height``, |x|, |y| ≤ ``extent`` (paper Fig. 7's terrain).

    Its outgoing radiance is (albedo / π) times the irradiance from the point
    sources (through air and cloud in the reference); nothing lies below it.
    """

    enabled: bool = False
    """Whether the scene has a ground; off, rays go on below z = height as before."""
    height: float = 0.0
    """z of the plane, km, in [−10, 10]; must lie below the camera and the cloud box."""
    albedo: Vec3 = (0.15, 0.15, 0.15)
    """Diffuse reflectance per wavelength sample (675, 520, 460 nm), each in [0, 1]."""
    extent: float = 100.0
    """Half-size of the square, km, in [1, 10000] (both renderers cut the plane there)."""

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise SceneError("enabled", self.enabled, "must be true or false")
        V.in_range("height", self.height, -10.0, 10.0)
        _set(self, "albedo", V.vec("albedo", self.albedo, lo=0.0))
        for i, a in enumerate(self.albedo):
            V.in_range(f"albedo[{i}]", a, 0.0, 1.0)
        V.in_range("extent", self.extent, 1.0, 10000.0)


@dataclass(frozen=True)
class AtmosphereSpec:
    """Where the air ends, and the sky beyond it (paper Fig. 6e,f's sunset).

    Unbounded (the default, every night scene): the uniform air fills all
    space. Bounded: the air fills the box |x|, |y| ≤ ``extent``,
    ``bottom`` ≤ z ≤ ``top``; outside it is vacuum, and every ray that leaves
    the box sees a uniform sky of radiance ``sky_radiance`` (a Mitsuba
    ``constant`` emitter at infinity). The sun (:class:`SunSpec`) shines into
    the box from outside, so its light is reddened by the air on its way in
    (:mod:`scene.atmosphere`).
    """

    bounded: bool = False
    """Whether the air ends at the box below; false: the air is unbounded and the other fields unused."""
    top: float = 10.0
    """z of the air's top, km, in (−100, 100]."""
    bottom: float = -1.0
    """z of the air's bottom, km, in [−100, top)."""
    extent: float = 400.0
    """Half-size of the air box along x and y, km, in [1, 10000]."""
    sky_radiance: Vec3 = (0.0, 0.0, 0.0)
    """Radiance of the sky beyond the air, W km⁻² sr⁻¹ per wavelength sample (675, 520, 460 nm), each ≥ 0."""

    def __post_init__(self):
        if not isinstance(self.bounded, bool):
            raise SceneError("bounded", self.bounded, "must be true or false")
        V.in_range("top", self.top, -100.0, 100.0, lo_open=True)
        V.in_range("bottom", self.bottom, -100.0, self.top, hi_open=True)
        V.in_range("extent", self.extent, 1.0, 10000.0)
        _set(self, "sky_radiance", V.vec("sky_radiance", self.sky_radiance, lo=0.0))
        if not self.bounded and max(self.sky_radiance) > 0.0:
            raise SceneError("sky_radiance", self.sky_radiance,
                             "must be 0 unless bounded = true (no sky light crosses unbounded air)")

    def box(self) -> tuple[Vec3, Vec3]:
        """(lower, upper) corners of the air box, km."""
        e = self.extent
        return (-e, -e, self.bottom), (e, e, self.top)


@dataclass(frozen=True)
class SunSpec:
    """A sun: a directional light outside a bounded atmosphere (paper Fig. 6e,f).

    Its light enters the air box from ``direction`` and is attenuated by the
    air on its way in; at a low elevation the path is long and the blue is
    scattered out first: the sunset's red comes from the scene's own air model.
    """

    enabled: bool = False
    """Whether the scene has a sun (needs ``atmosphere.bounded = true``)."""
    elevation_deg: float = 5.0
    """Angle of the sun above the horizon, degrees, in (0, 90] (≤ 0: the sun is below the horizon)."""
    azimuth_deg: float = 90.0
    """Direction of the sun in the ground plane, degrees from +x toward +y, in [−360, 360]."""
    irradiance: Vec3 = (1.0, 1.0, 1.0)
    """Irradiance on a plane facing the sun, before the air, W km⁻² per wavelength sample, each ≥ 0."""

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise SceneError("enabled", self.enabled, "must be true or false")
        e = V.finite("elevation_deg", self.elevation_deg)
        if e <= 0.0:
            raise SceneError("elevation_deg", e, "must be in (0, 90]: the sun is below the horizon")
        V.in_range("elevation_deg", e, 0.0, 90.0, lo_open=True)
        V.in_range("azimuth_deg", self.azimuth_deg, -360.0, 360.0)
        _set(self, "irradiance", V.vec("irradiance", self.irradiance, lo=0.0))

    def direction(self) -> Vec3:
        """ω_s: the unit vector from the scene toward the sun."""
        e, a = math.radians(self.elevation_deg), math.radians(self.azimuth_deg)
        return (math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))


CLOUD_GENERATORS = ("thundercloud", "file", "none")


@dataclass(frozen=True)
class CloudSpec:
    """A cloud as a voxel density grid turned into metaballs (paper §4.2).

    A metaball sits at every non-empty voxel centre with centre density q equal
    to the voxel density and effective radius R; the continuous density
    ρ_c(x) = Σ_j q_j f(|x − c_j| / R) (Wyvill's soft-object field, [17]) is what
    both renderers see. Cloud extinction is σ_t,c = κ_c ρ_c (paper Eq. 10),
    scattering σ_s,c = ω_c κ_c ρ_c, phase Henyey–Greenstein with asymmetry g.
    """

    generator: str = "thundercloud"
    """'thundercloud' (procedural tower and anvil), 'file' (a .npy grid) or 'none' (no cloud)."""
    path: str = ""
    """For generator = 'file': path of a float .npy array (nx, ny, nz), relative to the scene file."""
    seed: int = 1
    """Seed of the procedural generator, in [0, 2³¹)."""
    resolution: tuple[int, int, int] = (64, 64, 32)
    """Voxels along x, y, z for the procedural generator, each in [2, 1024]."""
    box_min: Vec3 = (-4.0, -4.0, 1.0)
    """Lower corner of the voxel grid's box, km."""
    box_max: Vec3 = (4.0, 4.0, 9.0)
    """Upper corner of the voxel grid's box, km; each component > box_min."""
    size: float = 1.0
    """Size knob of the procedural cloud: scales tower and anvil radii relative to the box, in (0, 2]."""
    density_scale: float = 1.0
    """Peak voxel density of the procedural cloud (dimensionless), in (0, 100]."""
    kappa: float = 20.0
    """κ_c: cloud extinction per unit density, km⁻¹, in [0, 1e5]."""
    albedo: Vec3 = (0.99, 0.99, 0.99)
    """ω_c: cloud single-scattering albedo per wavelength sample, each in [0, 1]."""
    g: float = 0.85
    """Henyey–Greenstein asymmetry of cloud droplets, in (−1, 1)."""
    metaball_radius: float = 0.2
    """R: effective radius of the metaballs, km, in (0, 100]."""

    def __post_init__(self):
        V.one_of("generator", self.generator, CLOUD_GENERATORS)
        if self.generator == "file" and not self.path:
            raise SceneError("path", self.path, "must name a .npy file when generator = 'file'")
        if self.generator == "file" and not os.path.isfile(self.path):
            raise SceneError("path", self.path, "must be an existing .npy file (relative to the scene file)")
        V.positive_int("seed", self.seed, 0, 2**31 - 1)
        if not isinstance(self.resolution, (tuple, list)) or len(self.resolution) != 3:
            raise SceneError("resolution", self.resolution, "must be a list of 3 integers")
        for i, n in enumerate(self.resolution):
            V.positive_int(f"resolution[{i}]", n, 2, 1024)
        _set(self, "resolution", tuple(self.resolution))
        _set(self, "box_min", V.vec("box_min", self.box_min))
        _set(self, "box_max", V.vec("box_max", self.box_max))
        for i in range(3):
            if not self.box_max[i] > self.box_min[i]:
                raise SceneError(f"box_max[{i}]", self.box_max[i], f"must be > box_min[{i}] = {self.box_min[i]:g}")
        V.in_range("size", self.size, 0.0, 2.0, lo_open=True)
        V.in_range("density_scale", self.density_scale, 0.0, 100.0, lo_open=True)
        V.in_range("kappa", self.kappa, 0.0, 1e5)
        alb = V.vec("albedo", self.albedo)
        for i, a in enumerate(alb):
            V.in_range(f"albedo[{i}]", a, 0.0, 1.0)
        _set(self, "albedo", alb)
        V.in_range("g", self.g, -1.0, 1.0, lo_open=True, hi_open=True)
        V.in_range("metaball_radius", self.metaball_radius, 0.0, 100.0, lo_open=True)


@dataclass(frozen=True)
class StrokeSpec:
    """One lightning stroke, grown by Reed & Wyvill's method (paper §3, [1]).

    A main channel starts at ``start`` and grows segment by segment; each new
    segment turns from the previous direction by an angle drawn from
    N(angle_mean_deg, angle_sd_deg) about a random axis, with a length drawn
    uniformly in [0.5, 1.5] × segment_length. At each joint a branch is spawned
    with probability ``branch_probability``; a branch at level l has width and
    intensity ``ratio``^l times the main channel's (paper §3). With ``target``
    set, the main channel is steered to end exactly there (the paper's future
    work: user-specified initial and destination points).
    """

    start: Vec3 = (0.0, 0.0, 4.0)
    """Initial point of the main channel, km (the paper starts it in the cloud)."""
    direction: Vec3 = (0.0, 0.0, -1.0)
    """Initial heading of the main channel (normalised)."""
    target: Vec3 | None = None
    """Destination of the main channel, km, or absent for a free stroke."""
    seed: int = 0
    """Seed of the stroke's random generator, in [0, 2³¹)."""
    length: float = 4.0
    """Length of the main channel (free strokes), km, in (0, 100]."""
    segment_length: float = 0.15
    """Mean segment length, km, in (0, 10]."""
    angle_mean_deg: float = 16.0
    """Mean turning angle between successive segments, degrees, in [0, 90] (Reed & Wyvill: about 16°)."""
    angle_sd_deg: float = 8.0
    """Standard deviation of the turning angle, degrees, in [0, 90]."""
    aim: float = 0.3
    """Steering weight toward ``target`` per segment, in (0, 1]; unused for free strokes."""
    branch_probability: float = 0.15
    """Probability of spawning a branch at each joint, in [0, 1]."""
    branch_angle_deg: float = 35.0
    """Mean angle of a branch from its parent's direction, degrees, in [0, 90]."""
    branch_length_ratio: float = 0.35
    """A branch's length as a fraction of its parent's remaining length, in (0, 1]."""
    branch_levels: int = 2
    """Deepest branching level (0 = main channel only), in [0, 6]."""
    ratio: float = 0.5
    """Width and intensity multiplier per branching level (paper §3), in (0, 1]."""
    width_px: float = 3.0
    """Line width of the main channel in pixels (paper: OpenGL line drawing), in (0, 64]."""
    intensity: float = 1.0e3
    """Linear radiant intensity of the main channel, W sr⁻¹ km⁻¹, in (0, 1e12]."""
    color: Vec3 = (1.0, 1.0, 1.0)
    """User colour of the lightning in linear display sRGB, each ≥ 0 (converted to the wavelength samples)."""
    stop_z: float = 0.0
    """Strokes end where they reach this height (the ground), km."""

    def __post_init__(self):
        _set(self, "start", V.vec("start", self.start))
        _set(self, "direction", V.nonzero_vec("direction", self.direction))
        if self.target is not None:
            _set(self, "target", V.vec("target", self.target))
            if math.dist(self.target, self.start) < 1e-9:
                raise SceneError("target", self.target, "must differ from start (a zero-length stroke)")
        V.positive_int("seed", self.seed, 0, 2**31 - 1)
        V.in_range("length", self.length, 0.0, 100.0, lo_open=True)
        V.in_range("segment_length", self.segment_length, 0.0, 10.0, lo_open=True)
        V.in_range("angle_mean_deg", self.angle_mean_deg, 0.0, 90.0)
        V.in_range("angle_sd_deg", self.angle_sd_deg, 0.0, 90.0)
        V.in_range("aim", self.aim, 0.0, 1.0, lo_open=True)
        V.in_range("branch_probability", self.branch_probability, 0.0, 1.0)
        V.in_range("branch_angle_deg", self.branch_angle_deg, 0.0, 90.0)
        V.in_range("branch_length_ratio", self.branch_length_ratio, 0.0, 1.0, lo_open=True)
        V.positive_int("branch_levels", self.branch_levels, 0, 6)
        V.in_range("ratio", self.ratio, 0.0, 1.0, lo_open=True)
        V.in_range("width_px", self.width_px, 0.0, 64.0, lo_open=True)
        V.in_range("intensity", self.intensity, 0.0, 1e12, lo_open=True)
        _set(self, "color", V.vec("color", self.color, lo=0.0))
        if max(self.color) <= 0.0:
            raise SceneError("color", self.color, "must have a component > 0")
        V.finite("stop_z", self.stop_z)
        if self.start[2] <= self.stop_z:
            raise SceneError("start", self.start, f"start[2] must be above stop_z = {self.stop_z:g}")


@dataclass(frozen=True)
class SourcesSpec:
    """Point light sources placed along the strokes (paper §3, Eq. 6).

    Give either ``spacing`` (Δl) or ``count`` (n, then Δl = total length / n);
    with neither, ``count`` is 50 (the paper's Fig. 5).
    Each source carries I_k(λ) = (linear intensity of its segment) × Δl, W sr⁻¹:
    the paper's factor Δl in Eq. 6 is folded into I_k.
    """

    spacing: float | None = None
    """Δl: distance between adjacent point sources along the strokes, km, in (0, 10]."""
    count: int | None = None
    """n: total number of point sources over all strokes, in [1, 100000]."""

    def __post_init__(self):
        if self.spacing is None and self.count is None:
            _set(self, "count", 50)
        if self.spacing is not None and self.count is not None:
            raise SceneError("spacing", self.spacing, "give exactly one of sources.spacing and sources.count")
        if self.spacing is not None:
            V.in_range("spacing", self.spacing, 0.0, 10.0, lo_open=True)
        if self.count is not None:
            V.positive_int("count", self.count, 1, 100000)


@dataclass(frozen=True)
class KeyframeSpec:
    """One key frame of a camera path: where the eye is and what it looks at."""

    position: Vec3 = (0.0, -12.0, 1.0)
    """Eye position, km."""
    look_at: Vec3 = (0.0, 0.0, 3.0)
    """A point on the optical axis, km; must differ from ``position``."""

    def __post_init__(self):
        _set(self, "position", V.vec("position", self.position))
        _set(self, "look_at", V.vec("look_at", self.look_at))
        if math.dist(self.position, self.look_at) < 1e-9:
            raise SceneError("look_at", self.look_at, "must differ from position")


@dataclass(frozen=True)
class AnimationSpec:
    """A camera path (paper §4.3: the camera goes around the clouds, then approaches them).

    The eye and the look-at point follow Catmull–Rom splines through the key
    frames, at ``frames`` evenly spaced parameters from the first key frame to
    the last (:func:`scene.camera.camera_path`); the camera's other settings
    (up, fov, resolution) stay those of ``camera``. No key frames: no animation.
    """

    frames: int = 30
    """Number of frames, in [1, 100000]."""
    keyframes: tuple[KeyframeSpec, ...] = ()
    """The key frames: none, or at least two."""

    def __post_init__(self):
        V.positive_int("frames", self.frames, 1, 100000)
        _set(self, "keyframes", tuple(self.keyframes))
        if len(self.keyframes) == 1:
            raise SceneError("keyframes", "1 key frame", "must hold none or at least two key frames")


@dataclass(frozen=True)
class FlashesSpec:
    """Random lightning flashes over an animation (paper Fig. 7's flight simulation; :mod:`scene.flashes`).

    Each flash is a copy of the scene's first stroke that starts at a random
    voxel centre of the cloud (density ≥ ``min_density`` of the peak) and is
    steered to a random point on the ground below it, within ``spread`` km; it
    is lit from a random time in [0, frames / fps) for a random duration in
    [``duration_min_s``, ``duration_max_s``]. A frame is the scene with the
    strokes of the flashes lit at its time (none lit: a black night frame).
    ``count`` = 0: no flashes, the animation keeps the scene's strokes.
    """

    count: int = 0
    """Number of flashes, in [0, 1000]."""
    seed: int = 0
    """Seed of the schedule, in [0, 2³¹)."""
    fps: float = 10.0
    """Frames per second of the animation, in (0, 1000]."""
    duration_min_s: float = 0.1
    """Shortest flash, s, in (0, duration_max_s]."""
    duration_max_s: float = 0.4
    """Longest flash, s, in [duration_min_s, 0.5) (the paper: under 0.5 s)."""
    min_density: float = 0.5
    """Start voxels have at least this fraction of the peak density, in [0, 1)."""
    spread: float = 2.0
    """Horizontal distance of a flash's ground point from its start, at most, km, in [0, 50]."""

    def __post_init__(self):
        V.positive_int("count", self.count, 0, 1000)
        V.positive_int("seed", self.seed, 0, 2**31 - 1)
        V.in_range("fps", self.fps, 0.0, 1000.0, lo_open=True)
        V.in_range("duration_max_s", self.duration_max_s, 0.0, 0.5, lo_open=True, hi_open=True)
        V.in_range("duration_min_s", self.duration_min_s, 0.0, self.duration_max_s, lo_open=True)
        V.in_range("min_density", self.min_density, 0.0, 1.0, hi_open=True)
        V.in_range("spread", self.spread, 0.0, 50.0)


@dataclass(frozen=True)
class Scene:
    """A whole storm: what both renderers render."""

    name: str = "scene"
    """Short name, used in result paths."""
    description: str = ""
    """Free text."""
    camera: CameraSpec = field(default_factory=CameraSpec)
    """The viewpoint."""
    air: AirSpec = field(default_factory=AirSpec)
    """The uniform air."""
    cloud: CloudSpec = field(default_factory=CloudSpec)
    """The cloud."""
    strokes: tuple[StrokeSpec, ...] = (StrokeSpec(),)
    """The lightning strokes (at least one)."""
    sources: SourcesSpec = field(default_factory=SourcesSpec)
    """How point sources are placed on the strokes."""
    fastpath: FastpathSettings = field(default_factory=FastpathSettings)
    """The fast path's settings (:mod:`scene.settings`)."""
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)
    """The reference's settings (:mod:`scene.settings`)."""
    animation: AnimationSpec = field(default_factory=AnimationSpec)
    """An optional camera path (``python -m experiments animate``)."""
    ground: GroundSpec = field(default_factory=GroundSpec)
    """An optional ground plane."""
    flashes: FlashesSpec = field(default_factory=FlashesSpec)
    """Optional random flashes over the animation (they replace the strokes frame by frame)."""
    atmosphere: AtmosphereSpec = field(default_factory=AtmosphereSpec)
    """Optional bounds of the air and the sky beyond them."""
    sun: SunSpec = field(default_factory=SunSpec)
    """An optional sun."""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or any(c in self.name for c in "/\\ "):
            raise SceneError("name", self.name, "must be a non-empty string without '/', '\\' or spaces")
        _set(self, "strokes", tuple(self.strokes))
        if len(self.strokes) < 1:
            raise SceneError("strokes", [], "must hold at least one stroke")
        g = self.ground
        if g.enabled:
            if self.camera.position[2] <= g.height:
                raise SceneError("ground.height", g.height,
                                 f"must lie below the camera (camera.position z = {self.camera.position[2]:g} km)")
            bottom = self.cloud.box_min[2] - self.cloud.metaball_radius  # the metaballs reach that far down
            if self.cloud.generator != "none" and bottom < g.height:
                raise SceneError("ground.height", g.height,
                                 f"must lie below the cloud (cloud.box_min z − metaball_radius = {bottom:g} km)")
            for i, st in enumerate(self.strokes):
                if st.stop_z < g.height:
                    raise SceneError(f"strokes[{i}].stop_z", st.stop_z,
                                     f"must be >= ground.height = {g.height:g} km (a stroke ends at the ground)")
        self._check_atmosphere()

    def _check_atmosphere(self):
        a = self.atmosphere
        if self.sun.enabled and not a.bounded:
            raise SceneError("sun.enabled", True,
                             "needs atmosphere.bounded = true (in unbounded air no sunlight arrives)")
        if not a.bounded:
            return
        lo, hi = a.box()

        def inside(p, margin=0.0):
            return all(lo[i] + margin < p[i] < hi[i] - margin for i in range(3))

        if not inside(self.camera.position):
            raise SceneError("camera.position", self.camera.position,
                             f"must lie inside the air (atmosphere box {lo} … {hi} km)")
        if self.cloud.generator != "none":
            r = self.cloud.metaball_radius
            if not all(self.cloud.box_min[i] - r >= lo[i] and self.cloud.box_max[i] + r <= hi[i] for i in range(3)):
                raise SceneError("cloud.box_max", self.cloud.box_max,
                                 f"the cloud box (plus metaball_radius) must lie inside the air box {lo} … {hi} km")
        for i, st in enumerate(self.strokes):
            if not inside(st.start):
                raise SceneError(f"strokes[{i}].start", st.start, f"must lie inside the air box {lo} … {hi} km")
            if st.stop_z < a.bottom:
                raise SceneError(f"strokes[{i}].stop_z", st.stop_z,
                                 f"must be >= atmosphere.bottom = {a.bottom:g} km")
        g = self.ground
        if g.enabled:
            if g.height <= a.bottom:  # on the box's face, a ray's exit and ground hit tie up to rounding
                raise SceneError("ground.height", g.height, f"must be > atmosphere.bottom = {a.bottom:g} km")
            if g.extent > a.extent:
                raise SceneError("ground.extent", g.extent, f"must be <= atmosphere.extent = {a.extent:g} km")
