"""Passes, merging, resuming and the cache of reference renders."""

import numpy as np
import pytest

import scene
from groundtruth.backend import BackendError, has_cuda, resolve_variant
from groundtruth.reference import MissingReference, ReferenceSettings, merge_passes, reference, split_halves


def test_merge_of_pass_moments_equals_pooled_statistics():
    rng = np.random.default_rng(0)
    samples = [rng.exponential(size=(n, 2, 3, 3)) for n in (5, 9, 14)]
    m1 = [s.mean(axis=0) for s in samples]
    m2 = [(s * s).mean(axis=0) for s in samples]
    mean, var = merge_passes([5, 9, 14], m1, m2)
    pooled = np.concatenate(samples)
    np.testing.assert_allclose(mean, pooled.mean(axis=0))
    np.testing.assert_allclose(var, pooled.var(axis=0, ddof=1) / len(pooled))


@pytest.fixture
def small(tiny_scene, tmp_path, monkeypatch):
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    s = scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12})
    return scene.build_storm(s), ReferenceSettings(spp=16, passes=2, width=16, height=12), tmp_path


def test_render_is_cached_and_resumes_after_a_kill(mitsuba_variant, small):
    storm, settings, tmp = small
    settings = ReferenceSettings(**{**settings.__dict__, "variant": mitsuba_variant})
    first = reference(storm, settings, progress=False)
    assert first.sidecar["spp"] == 16 and first.sidecar["passes"] == 2 and first.sidecar["variant"] == mitsuba_variant
    assert np.all(first.variance >= 0) and first.mean.mean() > 0
    again = reference(storm, settings, allow_render=False)  # from the cache
    np.testing.assert_array_equal(again.mean, first.mean)
    # A render killed after its first pass: the second pass and the merge are missing.
    root = first.path
    for f in ("mean.exr", "sidecar.json", "passes/pass-0001.exr", "passes/pass-0001.json"):
        (root / f).unlink()
    resumed = reference(storm, settings, progress=False)
    np.testing.assert_allclose(resumed.mean, first.mean, rtol=1e-6)
    assert not list(root.rglob("*.tmp*"))
    # the two halves (even and odd passes) average to the whole, and differ (independent seeds)
    a, b = split_halves(resumed)
    np.testing.assert_allclose(0.5 * (a + b), resumed.mean, rtol=1e-5, atol=1e-7 * resumed.mean.max())
    assert not np.allclose(a, b)


def test_missing_reference_names_its_key_and_the_verbs_add_the_command(small):
    from experiments.references import reference as verbs_reference
    storm, settings, _ = small
    with pytest.raises(MissingReference) as err:
        reference(storm, settings, allow_render=False)
    assert err.value.key == settings.key(storm.physical_hash) and err.value.command is None
    with pytest.raises(MissingReference) as err:
        verbs_reference(storm, settings, scene_ref="tiny", allow_render=False)
    assert "python -m experiments render tiny --renderer groundtruth" in err.value.command
    assert "--spp 16" in err.value.command and "--width 16" in err.value.command


def test_settings_are_validated():
    with pytest.raises(ValueError, match="multiple of"):
        ReferenceSettings(spp=10, passes=3)
    with pytest.raises(ValueError, match="scattering"):
        ReferenceSettings(scattering="double")


@pytest.mark.skipif(has_cuda(), reason="this machine has CUDA")
def test_cuda_variant_without_a_gpu_is_a_clear_error():
    with pytest.raises(BackendError, match="NVIDIA GPU"):
        resolve_variant("cuda_ad_rgb")
    assert resolve_variant("auto") in ("llvm_ad_rgb", "scalar_rgb")


def test_the_key_tells_the_equiangular_estimators_apart():
    from experiments.references import make_command
    from groundtruth.reference import ReferenceSettings
    prod = ReferenceSettings(integrator="equiangular")
    first = ReferenceSettings(integrator="equiangular", sampling="kulla")
    assert prod.key("h") == "h-single-equiangular.product-256spp-64x48-s0"
    assert first.key("h") == "h-single-equiangular-256spp-64x48-s0"  # the first estimator's old keys stay valid
    assert ReferenceSettings().key("h") == "h-single-volpath-256spp-64x48-s0"
    assert "--sampling kulla" in make_command("tiny", first) and "--sampling" not in make_command("tiny", prod)
    with pytest.raises(ValueError, match="sampling"):
        ReferenceSettings(integrator="equiangular", sampling="other")


def test_rel_std_error_of_a_reference():
    from groundtruth.reference import rel_std_error
    mean = np.ones((4, 5, 3))
    var = np.full((4, 5, 3), 0.01)
    mean[0, 0] = 0.0  # an unlit pixel is left out
    r = rel_std_error(mean, var)
    assert r["pixels"] == 19
    assert r["median"] == pytest.approx(np.sqrt(0.03) / 3.0)
    assert r["image"] == pytest.approx(np.sqrt(0.01 * 60) / 57.0)


def test_noise_floor_of_the_mean_relative_error():
    """Two independent halves of a noisy reference give the mean |r − μ| / r of the whole: for Gaussian noise
    of σ per half (σ/√2 for the whole) it is σ/√2 · √(2/π) / μ."""
    from experiments.metrics import mean_rel_error, mean_rel_error_noise_floor
    rng = np.random.default_rng(5)
    mu, sigma = 2.0, 0.2
    a = mu + sigma * rng.standard_normal((200, 300, 3))
    b = mu + sigma * rng.standard_normal((200, 300, 3))
    r = 0.5 * (a + b)
    floor = mean_rel_error_noise_floor(r, a, b)
    want = sigma / np.sqrt(3) / np.sqrt(2) * np.sqrt(2 / np.pi) / mu   # channels averaged first: σ/√3
    assert floor == pytest.approx(want, rel=0.02)
    assert mean_rel_error(r, np.full_like(r, mu)) == pytest.approx(floor, rel=0.03)  # a perfect test scores it


def test_a_masks_mean_relative_error_and_its_complements_make_the_whole():
    """mean_rel_error and its noise floor over a mask and over its complement, weighted by their pixel counts,
    give the whole image's (the relative floor stays the whole image's max); a region with 4× the noise has 4×
    the floor (measured 3.98); a mask of the wrong shape is refused, an empty one gives NaN."""
    from experiments.metrics import mean_rel_error, mean_rel_error_noise_floor
    rng = np.random.default_rng(9)
    mu = 2.0
    sigma = np.where(np.arange(120)[None, :, None] < 40, 0.4, 0.1) * np.ones((80, 120, 3))
    a = mu + sigma * rng.standard_normal((80, 120, 3))
    b = mu + sigma * rng.standard_normal((80, 120, 3))
    r, t = 0.5 * (a + b), np.full((80, 120, 3), mu * 1.05)
    m = np.zeros((80, 120), bool)
    m[:, :40] = True
    f = m.mean()
    for fn, args in ((mean_rel_error, (r, t)), (mean_rel_error_noise_floor, (r, a, b))):
        whole, inside, outside = fn(*args), fn(*args, mask=m), fn(*args, mask=~m)
        assert f * inside + (1 - f) * outside == pytest.approx(whole, rel=1e-12)
    noisy, quiet = mean_rel_error_noise_floor(r, a, b, mask=m), mean_rel_error_noise_floor(r, a, b, mask=~m)
    assert noisy == pytest.approx(4 * quiet, rel=0.1)
    with pytest.raises(ValueError, match="mask"):
        mean_rel_error(r, t, mask=m[:, :10])
    assert np.isnan(mean_rel_error(r, t, mask=np.zeros_like(m)))
