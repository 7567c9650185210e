"""Error regression: the fast path against references stored in ``tests/references`` (experiments.regression).

A change that makes the fast path worse fails here. Each threshold is the
value measured when the case was stored (llvmpipe, commit of this file),
plus a margin for the float32 differences between GL drivers: a relative MSE
above it means the images moved away from the reference, not noise (the
reference's own noise is subtracted). Missing references skip with the
command that stores them.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import experiments.regression as regression
import groundtruth.reference as gr
import scene
from experiments.references import stored_root
from experiments.regression import CASES, Case
from groundtruth.reference import load_reference
from scene.exr import write_exr

# case: (measured, threshold) per metric; relative MSE with the reference's noise subtracted. Measured
# against the references of the product-sampling estimator (stored 2026-12-14; the first estimator's heavier
# tails had put tiny-cloud-only at 0.93 and fig5-T15 at 0.013).
BOUNDS = {
    "tiny": {"rel_mse": (0.8029, 0.81), "away": (0.6418, 0.65), "cloud": (0.7598, 0.77)},
    "tiny-T15": {"rel_mse": (0.6159, 0.625), "away": (0.0006, 0.002), "cloud": (0.0067, 0.012)},
    "fig5-T15": {"rel_mse": (0.0066, 0.009), "away": (0.00081, 0.002), "cloud": (0.0066, 0.010)},
    # the cloud alone is 3.2 % as bright as the reference (centre-sampled light in optically thick metaballs)
    "tiny-cloud-only": {"rel_mse": (0.9645, 0.975), "away": (0.7923, 0.80), "cloud": (0.7884, 0.80)},
    # ms-summary's references (stored 2026-12-14 with their passes): the paper's single scattering against
    # the single-scattering reference (the whole image's relative MSE is the channel's pixels at this size),
    # and the default multiple-scattering model (diffusion) against all orders, with its mean relative error
    # as ms-study measures it (the target is 0.10)
    "tiny-ms-single": {"rel_mse": (7.9814, 8.2), "away": (0.0007, 0.002), "cloud": (0.0098, 0.014)},
    "fig5-ms-single": {"rel_mse": (0.1142, 0.12), "away": (0.0017, 0.00372), "cloud": (0.0079, 0.00992)},
    # fig6e re-measured 2026-12-14 after the sky pass's exact sky light, its higher orders and the cloud's
    # shadow on the sunlit air (fastpath.beyond.sky_light, sky_transport, sun_shadow) and the glow's end at the air
    # box (fastpath.paper.glow.GlowSplat's air_box): single scattering in the cloud 0.0365 → 0.0392 (a too-dark
    # sky had hidden some of the glow's excess there)
    "fig6e-ms-single": {"rel_mse": (0.1689, 0.18), "away": (0.0084, 0.011), "cloud": (0.0392, 0.045)},
    # (re-stored 2026-12-24 by the vpl estimator; fig5 at the current preset, 45×30)
    "tiny-ms": {"mean_rel_error": (0.0840, 0.0882), "mean_rel_error_pooled4": (0.0619, 0.0651),
                "rel_mse": (1.3113, 1.38), "away": (0.0025, 0.00449), "cloud": (0.0033, 0.00526)},
    "fig5-ms": {"mean_rel_error": (0.1101, 0.116), "mean_rel_error_pooled4": (0.0868, 0.0912),
                "rel_mse": (0.5362, 0.563), "away": (0.0088, 0.0109), "cloud": (0.0328, 0.0349)},
    "fig6e-ms": {"mean_rel_error": (0.1022, 0.108), "mean_rel_error_pooled4": (0.0838, 0.088),
                 "rel_mse": (0.2647, 0.278), "away": (0.0252, 0.0273), "cloud": (0.0750, 0.0788)},
}


@pytest.fixture(scope="module")
def renderer(_gl_context):
    from fastpath.renderer import FastRenderer
    return FastRenderer(ctx=_gl_context)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fast_path_error_stays_under_its_measured_bound(case, renderer, gl_ctx):
    from experiments.regression import measure
    path = stored_root() / case.key()
    if not (path / "mean.exr").is_file():
        pytest.skip(f"no stored reference {case.key()}; store it with: python -m experiments store-references {case.name}")
    got = measure(case, renderer, load_reference(path))
    for metric, (measured, bound) in BOUNDS[case.name].items():
        assert bound is not None, f"{case.name}: no bound recorded for {metric} (measured now {got[metric]:.4g})"
        assert got[metric] <= bound, (f"{case.name}: {metric} = {got[metric]:.4g} exceeds its bound {bound} "
                                      f"(measured {measured} when stored)")


def test_the_fig5_cases_keep_the_scene_of_their_stored_references():
    """The preset moved on (issue #30); its cases' overrides still give their stored references' keys."""
    for case in CASES:
        if case.preset == "fig5":
            assert (Path(__file__).parents[1] / "references" / case.key() / "mean.exr").is_file(), case.name


def test_stored_references_are_located_by_the_environment_or_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.delenv("TESTBED_REFERENCES", raising=False)
    assert stored_root() == Path.cwd() / "tests" / "references"
    monkeypatch.setenv("TESTBED_REFERENCES", str(tmp_path))
    assert stored_root() == tmp_path


def test_a_case_that_keeps_its_passes_stores_them_and_the_store_gives_its_noise_floor(tmp_path, monkeypatch):
    """``store`` copies a multiple-scattering case's passes beside its mean (and its sidecar last), so the
    reference lookup finds it in the store and ``split_halves`` (the ms-study's noise floor) works there."""
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("TESTBED_REFERENCES", str(tmp_path / "store"))
    case = Case("t", "tiny", width=4, spp=2, passes=2, scattering="multiple", sampling="hybrid", keep_passes=True)
    key = case.key()
    src = tmp_path / "cache" / "references" / key
    assert gr.cache_root() / key == src
    (src / "passes").mkdir(parents=True)
    h = case.height()
    rng = np.random.default_rng(0)
    halves = [rng.random((h, 4, 3)), rng.random((h, 4, 3))]
    for p, m in enumerate(halves):
        write_exr(src / "passes" / f"pass-{p:04d}.exr", m, {"m2": m * m})
        (src / "passes" / f"pass-{p:04d}.json").write_text(json.dumps({"spp": 1, "seed": p, "seconds": 0.0}))
    (src / "passes" / "grid.json").write_text("{}")
    write_exr(src / "mean.exr", 0.5 * (halves[0] + halves[1]), {"variance": np.zeros((h, 4, 3))})
    (src / "sidecar.json").write_text(json.dumps({"key": key, "passes": 2, "spp": 2}))

    dst = regression.store(case, render=False)
    assert dst == tmp_path / "store" / key
    assert sorted(p.name for p in (dst / "passes").iterdir()) == ["grid.json", "pass-0000.exr", "pass-0000.json",
                                                                 "pass-0001.exr", "pass-0001.json"]
    assert not list(dst.rglob("*.tmp"))
    shutil.rmtree(src)  # now only the store has it
    ref = gr.reference(scene.build_storm(case.scene()), case.settings(), stored=stored_root(), allow_render=False)
    assert ref.path == dst
    a, b = gr.split_halves(ref)
    np.testing.assert_allclose(a, halves[0], rtol=1e-6)
    np.testing.assert_allclose(b, halves[1], rtol=1e-6)
