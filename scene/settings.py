"""The settings that shape a result: the scene file's ``[fastpath]`` and ``[reference]`` blocks.

Everything a renderer needs besides the physical scene lives here, once: the
fast path's paper parameters (table size, T, ε, the LOD, the transmittance
kernel, the impostors of §4.3), its extensions (the whole-ray glow, the
multiple-scattering approximations and their parameters) and the reference's
integrator and sampling. Frozen dataclasses, validated on construction with
:class:`scene.errors.SceneError` naming the field; :mod:`scene.tomlio`
prefixes the path (``fastpath.multiple_scattering.octaves.n``). CLI flags are
aliases that set these fields, and the resolved TOML beside every result
records them.

Named multiple-scattering models are TOML fragments in ``scene/fragments/``
(:func:`fragment`), applied with :func:`with_fragment`.
"""

from __future__ import annotations

import tomllib
from dataclasses import astuple, dataclass, field
from importlib import resources

from . import validate as V
from .errors import SceneError

MAX_SPP = 1 << 20
"""Most samples per pixel of a reference."""
MAX_REFERENCE_SEED = (2**32 - 1000) // 1000
"""Largest base seed of a reference: pass p renders with seed · 1000 + p, a 32-bit unsigned seed."""

TRANSMITTANCE_KERNELS = ("splat", "raymarch")
GLOW_MODELS = ("table", "sun2005")
TABLE_SPACINGS = ("auto", "uniform", "quadratic", "geometric")
CLOUD_MS = ("none", "octaves", "diffusion")
GLOW_MS = ("none", "octaves", "transport")
SCATTERING = ("single", "multiple")
INTEGRATORS = ("volpath", "equiangular")
SAMPLINGS = ("product", "directed", "hybrid", "vpl", "kulla")
MAX_VPL_PHOTONS = 4_194_304
MS_ESTIMATORS = ("equiangular.product", "equiangular.directed", "equiangular.hybrid", "equiangular.vpl", "volpath")
"""The multiple-scattering references a comparison may render: integrator.sampling, or stock volpath."""
VARIANTS = ("auto", "cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")


def _bool(name: str, value) -> None:
    if not isinstance(value, bool):
        raise SceneError(name, value, "must be true or false")


@dataclass(frozen=True)
class KernelSettings:
    """Resolution of the cloud's transmittance kernels (paper §4.2) and of the strokes' cloud transmittance."""

    face_size: int = 128
    """Splat kernel: texels along a cube face, in [8, 2048]."""
    shells: int = 32
    """Splat kernel: distance shells between the nearest and the farthest metaball, in [1, 256]."""
    volume_oversample: float = 2.0
    """Ray-march kernel: density texels per voxel edge, in [0.25, 8]."""
    march_step: float = 0.25
    """Ray-march kernel: step as a fraction of the voxel edge, in (0, 4]."""
    stroke_step: float = 0.02
    """Strokes' and sources' cloud transmittance to the eye: midpoint-rule step, km, in (0, 1]."""

    def __post_init__(self):
        V.positive_int("face_size", self.face_size, 8, 2048)
        V.positive_int("shells", self.shells, 1, 256)
        V.in_range("volume_oversample", self.volume_oversample, 0.25, 8.0)
        V.in_range("march_step", self.march_step, 0.0, 4.0, lo_open=True)
        V.in_range("stroke_step", self.stroke_step, 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class ImpostorSettings:
    """The hierarchical impostors of paper §4.3 (used by animations: ``animate``, ``impostors``)."""

    enabled: bool = False
    """Draw the cloud of an animation's frames with impostors (each frame then depends on the ones before)."""
    c_dist: float = 0.1
    """C_dist of Eq. (13): a node of level ≥ 1 is one impostor when R_l / r < C_dist (r: eye to node centre),
    in (0, 1) (paper §4.3: 0.1)."""
    c_ang_deg: float = 5.0
    """C_ang: a texture is re-rendered when the direction from its node to the eye has turned by more, degrees,
    in [0, 180] (paper §4.3: 5)."""
    texture_size: int = 0
    """Texels per side, 0 or in [8, 1024]; 0: from the image height, so that a texel of the largest impostors
    (R/r = C_dist) is no larger than a pixel, rounded up to a power of two."""
    crossfade_frames: int = 0
    """Beyond the paper: a re-rendered texture fades in over this many frames, in [0, 1000] (0: at once)."""

    def __post_init__(self):
        _bool("enabled", self.enabled)
        V.in_range("c_dist", self.c_dist, 0.0, 1.0, lo_open=True, hi_open=True)
        V.in_range("c_ang_deg", self.c_ang_deg, 0.0, 180.0)
        if self.texture_size != 0:
            V.positive_int("texture_size", self.texture_size, 8, 1024)
        V.positive_int("crossfade_frames", self.crossfade_frames, 0, 1000)


@dataclass(frozen=True)
class OctaveSettings:
    """The octave sum of multiple scattering (Wrenninge et al. 2013): term i has extinction aⁱ σ_t,
    contribution bⁱ and phase eccentricity cⁱ g. The defaults are theirs, a = b = c = ½."""

    n: int = 4
    """N: number of terms (1 is single scattering), in [1, 16]."""
    a: float = 0.5
    """Extinction scale per octave, in (0, 1]."""
    b: float = 0.5
    """Contribution scale per octave, in (0, 1]."""
    c: float = 0.5
    """Phase-eccentricity scale per octave, in [0, 1]."""

    def __post_init__(self):
        V.positive_int("n", self.n, 1, 16)
        V.in_range("a", self.a, 0.0, 1.0, lo_open=True)
        V.in_range("b", self.b, 0.0, 1.0, lo_open=True)
        V.in_range("c", self.c, 0.0, 1.0)

    def key(self) -> tuple:
        return (self.n, self.a, self.b, self.c)


@dataclass(frozen=True)
class TransportSettings:
    """The Monte Carlo of a point source's radiative transfer in the air behind the glow's table of higher
    orders (:mod:`fastpath.beyond.glow_transport`)."""

    photons: int = 200_000
    """Photons per channel, in [1000, 10⁸]; the table's relative noise goes as photons^−½."""
    seed: int = 0
    """Seed of the photons (the table is deterministic for a seed), in [0, 2³¹ − 1]."""
    n_tau: int = 96
    """Shells in τ over [0, τ_max], τ_max = σ_t √2 T (the table's farthest point), in [8, 1024]."""
    n_nu: int = 64
    """Bins of ν = ω_in · x̂ in the tally, in [8, 1024]."""
    n_mu: int = 65
    """Nodes of μ = ω · x̂ of ĵ, in [9, 1025]."""
    kill_margin: float = 6.0
    """Optical depths beyond τ_max at which a photon is dropped, in [1, 100]."""

    def __post_init__(self):
        V.positive_int("photons", self.photons, 1000, 10**8)
        V.positive_int("seed", self.seed, 0, 2**31 - 1)
        V.positive_int("n_tau", self.n_tau, 8, 1024)
        V.positive_int("n_nu", self.n_nu, 8, 1024)
        V.positive_int("n_mu", self.n_mu, 9, 1025)
        V.in_range("kill_margin", self.kill_margin, 1.0, 100.0)

    def key(self) -> tuple:
        return (self.photons, self.seed, self.n_tau, self.n_nu, self.n_mu, self.kill_margin)


@dataclass(frozen=True)
class DiffusionSettings:
    """The diffusion equation in the cloud (:mod:`fastpath.beyond.cloud_diffusion`): its grid, its solve, and
    how its light reaches the eye and the air."""

    coarsen: int = 1
    """Lattice cells per grid cell along each axis, in [1, 8] (the grid's cells are this many leaf voxels wide)."""
    min_optical_size: float = 0.5
    """σ_t h below which a cell is outside the cloud, in [0, 10] (h the cell's edge, km)."""
    density: str = "sampled"
    """How a cell gets its σ_t: 'sampled' (ρ_c at its lattice points, fringe included) or 'lumped' (the mass
    of the metaballs centred in it)."""
    first_moment: bool = True
    """Include the forward-scattering source −∇·(3D Q₁) (False: the isotropic source Q₀ only)."""
    rtol: float = 1e-6
    """Relative residual at which conjugate gradients stop, in (0, 1e-2]."""
    look: str = "exitant"
    """With the cloud's look from the diffusion: how a leaf takes its S_j^ms: 'exitant' (the diffusion's
    radiance leaving the faces of the leaf's cell that face the eye; 'surface' where none does), 'surface'
    (ω φ_d / 4π a mean free path below the metaball's surface toward the eye) or 'centre' (ω φ_d / 4π at its
    centre)."""
    air_sources: int = 16
    """With ``cloud_lights_air``: point sources for the light leaving the cloud into the air's glow, in
    [1, 1024]; each costs a glow splat over the coarse pass. With them each point source's glow keeps only
    the light the cloud does not capture (Ω_k)."""
    air_buildup: bool = False
    """With the transport glow: the point sources light the cloud with the air's buildup factor, the light
    the air scatters on the way included (False: the direct light only, Eq. 9)."""
    higher_orders: str = "diffuse-shadow"
    """With ``direct_shadow`` and the transport glow: how the cloud stands in the way of each source's higher
    orders in the air: 'diffuse-shadow', the cloud's shadow from the source spread over the directions the
    light came from, or 'isotropic', the factor 1 − Ω_k / 4π and the eye's visibility of the source."""
    air_profile: str = "exitant"
    """How a virtual source sends its light into the air: 'exitant', as its faces do, the diffusion's exitant
    radiance into their half-space, or 'isotropic' (Σ P / 4π in every direction)."""
    air_glow_scale: int = 6
    """The virtual sources' glow, and with ``direct_shadow`` the channel sources' higher orders, are drawn at
    1/this of the frame's resolution and upsampled (their light is smooth), in [1, 16]."""
    captured_directions: int = 1024
    """Directions per source of the captured solid angle Ω_k, which scales each source's deposits to the
    power the cloud takes from it, in [1, 65536]."""
    direct_shadow: bool = True
    """With ``cloud_lights_air``: each source's glow of single scattering takes the cloud's shadow from the
    source, per pixel, and its higher orders what ``higher_orders`` says (False: the whole glow takes the factor
    1 − Ω_k / 4π and the eye's visibility of the source)."""

    def __post_init__(self):
        V.positive_int("coarsen", self.coarsen, 1, 8)
        V.in_range("min_optical_size", self.min_optical_size, 0.0, 10.0)
        V.one_of("density", self.density, ("sampled", "lumped"))
        _bool("first_moment", self.first_moment)
        V.in_range("rtol", self.rtol, 0.0, 1e-2, lo_open=True)
        V.one_of("look", self.look, ("exitant", "surface", "centre"))
        V.positive_int("air_sources", self.air_sources, 1, 1024)
        _bool("air_buildup", self.air_buildup)
        V.one_of("higher_orders", self.higher_orders, ("diffuse-shadow", "isotropic"))
        V.one_of("air_profile", self.air_profile, ("exitant", "isotropic"))
        V.positive_int("air_glow_scale", self.air_glow_scale, 1, 16)
        V.positive_int("captured_directions", self.captured_directions, 1, 65536)
        _bool("direct_shadow", self.direct_shadow)

    def key(self) -> tuple:
        return astuple(self)


CLOUD_OCTAVES = OctaveSettings(n=4, a=0.5, b=0.95, c=0.5)
"""The cloud's octaves, chosen by ``python -m experiments ms-summary`` (results/ms-study/summary.json)."""
GLOW_OCTAVES = OctaveSettings(n=2, a=0.15, b=0.4, c=0.0)
"""The glow's octaves, chosen on tiny's air alone (results/ms-study/tiny-air-only)."""


@dataclass(frozen=True)
class MultipleScatteringSettings:
    """The fast path's approximations of multiple scattering (beyond the paper, which computes single
    scattering). All off is the paper's method; the named models are fragments (:func:`fragment`)."""

    cloud: str = "none"
    """The cloud's orders ≥ 2 toward the eye: 'none', 'octaves' (the octave sum in Eq. 9's light) or
    'diffusion' (the diffusion equation's radiance)."""
    glow: str = "none"
    """The air's higher orders in the glow's table: 'none', 'octaves' or 'transport' (the point source's
    radiative transfer, no fitted parameter)."""
    sky: bool = False
    """Under a sun or a sky (bounded air): their light's higher orders in the air, which also light the cloud in
    place of the sky."""
    cloud_lights_air: bool = False
    """The light the cloud sends out lights the air (the diffusion's escaping light as virtual sources in the
    glow; each source's glow keeps the light the cloud does not capture)."""
    min_truncation_km: float = 0.0
    """With any approximation on, the glow table's T is at least this, km, in [0, 1000]: the air's higher
    orders spread over many mean free paths, which the paper's T = 1.5 km cuts off."""
    octaves: OctaveSettings = CLOUD_OCTAVES
    """The cloud's octave sum (``cloud = 'octaves'``)."""
    glow_octaves: OctaveSettings = GLOW_OCTAVES
    """The glow's octave sum (``glow = 'octaves'``)."""
    transport: TransportSettings = field(default_factory=TransportSettings)
    """The glow's transport table (``glow = 'transport'``)."""
    diffusion: DiffusionSettings = field(default_factory=DiffusionSettings)
    """The cloud's diffusion (``cloud = 'diffusion'`` or ``cloud_lights_air``)."""

    def __post_init__(self):
        V.one_of("cloud", self.cloud, CLOUD_MS)
        V.one_of("glow", self.glow, GLOW_MS)
        _bool("sky", self.sky)
        _bool("cloud_lights_air", self.cloud_lights_air)
        V.in_range("min_truncation_km", self.min_truncation_km, 0.0, 1000.0)

    @property
    def active(self) -> bool:
        """Whether any approximation is on (else this is the paper's single scattering)."""
        return self.cloud != "none" or self.glow != "none" or self.sky or self.cloud_lights_air

    @property
    def solves_diffusion(self) -> bool:
        return self.cloud == "diffusion" or self.cloud_lights_air


@dataclass(frozen=True)
class FastpathSettings:
    """Everything that shapes a fast-path frame besides the physical scene."""

    table_size: int = 128
    """Glow lookup table resolution along u_eye and v_eye (paper §5: 128), in [8, 4096]."""
    truncation: float = 1.5
    """T: truncation distance of the glow integral (paper Eq. 5, §5: 1.5 km), km, in (0, 1000]."""
    table_spacing: str = "auto"
    """Node spacing of the glow table: 'uniform' (the paper's), 'quadratic', 'geometric' (step proportional to
    the distance from the source) or 'auto' (geometric where the window is optically thick)."""
    glow: str = "table"
    """The glow: 'table' (the paper's, truncated at T) or 'sun2005' (density-independent, whole rays)."""
    epsilon: float = 0.2
    """ε: LOD tolerance of Eq. 12 on max_λ I_k(λ) / r², W sr⁻¹ km⁻², in [0, 1e12] (paper §5: 0.2)."""
    lod: bool = True
    """Use the octree level of detail for cloud lighting (paper §4.2); off is ε = 0."""
    transmittance: str = "splat"
    """Light-to-metaball transmittance kernel: 'splat' (the paper's cube) or 'raymarch'."""
    kernels: KernelSettings = field(default_factory=KernelSettings)
    """Resolution of the transmittance kernels."""
    impostors: ImpostorSettings = field(default_factory=ImpostorSettings)
    """The hierarchical impostors of §4.3."""
    multiple_scattering: MultipleScatteringSettings = field(default_factory=MultipleScatteringSettings)
    """Approximations of multiple scattering (beyond the paper)."""

    def __post_init__(self):
        V.positive_int("table_size", self.table_size, 8, 4096)
        V.in_range("truncation", self.truncation, 0.0, 1000.0, lo_open=True)
        V.one_of("table_spacing", self.table_spacing, TABLE_SPACINGS)
        V.one_of("glow", self.glow, GLOW_MODELS)
        V.in_range("epsilon", self.epsilon, 0.0, 1e12)
        _bool("lod", self.lod)
        V.one_of("transmittance", self.transmittance, TRANSMITTANCE_KERNELS)
        if self.glow == "sun2005" and self.multiple_scattering.glow != "none":
            raise SceneError("multiple_scattering.glow", self.multiple_scattering.glow,
                             "must be 'none' with glow = 'sun2005' (the whole-ray table is single scattering)")

    @property
    def table_truncation(self) -> float:
        """T of the glow table: the scene's, raised to ``multiple_scattering.min_truncation_km`` when an
        approximation of multiple scattering is on."""
        ms = self.multiple_scattering
        return max(self.truncation, ms.min_truncation_km) if ms.active else self.truncation


@dataclass(frozen=True)
class ImageKernelSettings:
    """The image-space kernel estimate of multiple scattering (:mod:`groundtruth.kernel_estimate`): single
    scattering as rendered, the higher orders Gaussian-filtered with a radius chosen per pixel."""

    enabled: bool = True
    """Show the kernel estimate as a comparison's multiple-scattering image; false: the unfiltered reference."""
    gamma: float = 2.0
    """Half-width of the confidence intervals the radius is chosen by, standard deviations, in (0, 10]."""
    size_fraction: float = 8.0
    """The largest radius is the image's smaller side over this, in [2, 1000]: beyond, both blurs of the bias
    estimate approach the image's mean and it falls toward 0 while the true bias does not."""
    variance_pool: float = 1.0
    """Gaussian (pixels) each pixel's variance is pooled over, the larger of its own and the pooled taken, in
    [0, 16] (0: its own): a few samples' variance understates a heavy tail where no rare path landed."""
    limit_window: int = 5
    """Side (pixels) of the median filter over the map of chosen radii, odd, in [1, 99]."""

    def __post_init__(self):
        _bool("enabled", self.enabled)
        V.in_range("gamma", self.gamma, 0.0, 10.0, lo_open=True)
        V.in_range("size_fraction", self.size_fraction, 2.0, 1000.0)
        V.in_range("variance_pool", self.variance_pool, 0.0, 16.0)
        V.positive_int("limit_window", self.limit_window, 1, 99)
        if self.limit_window % 2 == 0:
            raise SceneError("limit_window", self.limit_window, "must be odd")


@dataclass(frozen=True)
class ReferenceSettings:
    """What a reference render is, besides the scene and its image size."""

    scattering: str = "single"
    """'single' (orders 1, what the paper computes) or 'multiple' (all orders)."""
    integrator: str = "volpath"
    """'volpath' (Mitsuba's stock) or 'equiangular' (the testbed's, :mod:`groundtruth.estimators`)."""
    sampling: str = "product"
    """The equiangular integrator's estimator: 'product', 'directed', 'hybrid', 'vpl' (the hybrid with the air's
    higher orders gathered from virtual point lights) or 'kulla'; 'product' with ``integrator = 'volpath'``."""
    spp: int = 64
    """Total samples per pixel over all passes, in [1, MAX_SPP = 1048576]; a multiple of ``passes``."""
    passes: int = 4
    """Independent passes (distinct seeds), in [1, 1000]."""
    seed: int = 0
    """Base seed; pass p uses seed · 1000 + p, in [0, MAX_REFERENCE_SEED = 4294966]."""
    variant: str = "auto"
    """Mitsuba variant: 'auto' (cuda_ad_rgb with a GPU, else llvm_ad_rgb), or one named."""
    grid_tolerance: float = 0.01
    """Mean relative transmittance error allowed for the cloud's medium grid, in (0, 1)."""
    photons_per_sample: float = 0.1
    """The hybrid's photons per camera sample, in (0, 64]: how its time is split between its two unbiased
    halves (the path tracer's and the light tracer's paths), so it changes the variance, not the mean. The
    default was chosen from short ``convergence`` runs, which understate the light tracer's error
    (docs/multiple-scattering.md, "How far a short run's spread understates its error")."""
    vpl_photons: int = 2500
    """The ``vpl`` estimator's photons per pass, in [8, MAX_VPL_PHOTONS = 4194304], whose air vertices are its
    virtual point lights: like ``photons_per_sample``, it moves time between unbiased parts and changes
    the variance, not the mean. Its gather costs lights × pixels."""
    weight_windows: bool = False
    """Whether the ``hybrid`` and ``vpl`` light tracers split and roulette their photons by an importance
    learned from a pilot before the first pass (:mod:`groundtruth.estimators.weight_window`): it changes the
    variance, not the mean."""
    ms_estimator: str = "equiangular.vpl"
    """The multiple-scattering reference a comparison (``compare``, ``figures``) renders beside its
    single-scattering one (always 'equiangular.product'): one of :data:`MS_ESTIMATORS`; 'vpl', the fastest to
    a per-pixel error on fig5 (``convergence``, results/convergence/fig5-90-held-out) and exact in grey air
    (results/infinite-medium/vpl-0.999-seed1)."""
    image_kernel: ImageKernelSettings = field(default_factory=ImageKernelSettings)
    """How a comparison filters its multiple-scattering reference."""

    def __post_init__(self):
        V.one_of("scattering", self.scattering, SCATTERING)
        V.one_of("integrator", self.integrator, INTEGRATORS)
        V.one_of("sampling", self.sampling, SAMPLINGS)
        if self.integrator == "volpath" and self.sampling != "product":
            raise SceneError("sampling", self.sampling, "applies to integrator = 'equiangular' only; with "
                                                        "'volpath' it must be 'product' (the default)")
        V.positive_int("spp", self.spp, 1, MAX_SPP)
        V.positive_int("passes", self.passes, 1, 1000)
        if self.spp % self.passes:
            raise SceneError("spp", self.spp, f"must be a multiple of passes = {self.passes}")
        V.positive_int("seed", self.seed, 0, MAX_REFERENCE_SEED)
        V.one_of("variant", self.variant, VARIANTS)
        V.in_range("grid_tolerance", self.grid_tolerance, 0.0, 1.0, lo_open=True, hi_open=True)
        V.in_range("photons_per_sample", self.photons_per_sample, 0.0, 64.0, lo_open=True)
        V.positive_int("vpl_photons", self.vpl_photons, 8, MAX_VPL_PHOTONS)
        _bool("weight_windows", self.weight_windows)
        if self.weight_windows and self.sampling not in ("hybrid", "vpl"):
            raise SceneError("weight_windows", self.weight_windows, "applies to sampling = 'hybrid' or 'vpl' only")
        V.one_of("ms_estimator", self.ms_estimator, MS_ESTIMATORS)


FRAGMENTS_DIR = resources.files("scene") / "fragments"


def fragment_names() -> list[str]:
    """The named setting fragments shipped in ``scene/fragments/`` (e.g. 'ms-diffusion')."""
    return sorted(p.name[:-5] for p in FRAGMENTS_DIR.iterdir() if p.name.endswith(".toml"))


def fragment(name: str) -> dict:
    """A named fragment: a partial scene dict (e.g. ``{"fastpath": {"multiple_scattering": {...}}}``)."""
    path = FRAGMENTS_DIR / f"{name}.toml"
    if not path.is_file():
        raise SceneError("<fragment>", name, f"must be one of {', '.join(fragment_names())}")
    return tomllib.loads(path.read_text())


LEGACY_RENDER = {"table_size": ("fastpath", "table_size"), "truncation": ("fastpath", "truncation"),
                 "epsilon": ("fastpath", "epsilon"), "lod": ("fastpath", "lod"),
                 "transmittance": ("fastpath", "transmittance"), "c_dist": ("fastpath", "impostors", "c_dist"),
                 "c_ang_deg": ("fastpath", "impostors", "c_ang_deg"), "spp": ("reference", "spp"),
                 "seed": ("reference", "seed")}
"""Where each field of the scene files' former ``[render]`` block lives now."""


def migrate_render_block(data: dict) -> dict:
    """A scene dict whose former ``[render]`` block is moved into ``[fastpath]`` and ``[reference]`` (scene
    files written before the settings moved still load, and hash as they did: :mod:`scene.hashing`)."""
    if "render" not in data:
        return data
    data = dict(data)
    render = data.pop("render")
    if not isinstance(render, dict):
        raise SceneError("render", render, "must be a table")
    for key, value in render.items():
        if key not in LEGACY_RENDER:
            raise SceneError(f"render.{key}", value, f"unknown key; allowed keys here: {', '.join(LEGACY_RENDER)}")
        *parents, last = LEGACY_RENDER[key]
        node = data
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise SceneError(p, node, "must be a table")
        if last in node:
            raise SceneError(f"render.{key}", value, f"is given twice: also as {'.'.join(LEGACY_RENDER[key])}")
        node[last] = value
    return data


MS_MODELS = ("octaves", "transport", "diffusion", "diffusion-cloud")
"""The named multiple-scattering models (fragments ``ms-<name>``: :func:`scene.tomlio.multiple_scattering_model`)."""
DEFAULT_MS_MODEL = "diffusion"
"""The model ``compare`` and ``figures`` use: ``ms-summary``'s ``best_model`` (results/ms-study/summary.json)."""
ABLATIONS = ("diffusion-unshadowed", "diffusion-buildup", "diffusion-isotropic-air-sources",
             "diffusion-isotropic-higher-orders")
"""Variants of ``diffusion`` that ``ms-study`` also measures, to show what one of their parts does; never a
default."""
