"""Error regression: the fast path against references stored in ``tests/references`` (experiments.regression).

A change that makes the fast path worse fails here. Each threshold is the
value measured when the case was stored (llvmpipe, commit of this file),
plus a margin for the float32 differences between GL drivers: a relative MSE
above it means the images moved away from the reference, not noise (the
reference's own noise is subtracted). Missing references skip with the
command that stores them.
"""

import pytest

from experiments.regression import CASES, STORE
from groundtruth.reference import load_reference

# case: (measured, threshold) per metric; relative MSE with the reference's noise subtracted. Measured
# against the references of the product-sampling estimator (stored 2026-12-14; the first estimator's heavier
# tails had put tiny-cloud-only at 0.93 and fig5-T15 at 0.013).
BOUNDS = {
    "tiny": {"rel_mse": (0.8029, 0.81), "away": (0.6418, 0.65), "cloud": (0.7598, 0.77)},
    "tiny-T15": {"rel_mse": (0.6159, 0.625), "away": (0.0006, 0.002), "cloud": (0.0067, 0.012)},
    "fig5-T15": {"rel_mse": (0.0066, 0.009), "away": (0.00081, 0.002), "cloud": (0.0066, 0.010)},
    # the cloud alone is 3.2 % as bright as the reference (centre-sampled light in optically thick metaballs)
    "tiny-cloud-only": {"rel_mse": (0.9645, 0.975), "away": (0.7923, 0.80), "cloud": (0.7884, 0.80)},
}


@pytest.fixture(scope="module")
def renderer(_gl_context):
    from fastpath.renderer import FastRenderer
    return FastRenderer(ctx=_gl_context)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fast_path_error_stays_under_its_measured_bound(case, renderer, gl_ctx):
    from experiments.regression import measure
    path = STORE / case.key()
    if not (path / "mean.exr").is_file():
        pytest.skip(f"no stored reference {case.key()}; store it with: python -m experiments store-references {case.name}")
    got = measure(case, renderer, load_reference(path))
    for metric, (measured, bound) in BOUNDS[case.name].items():
        assert bound is not None, f"{case.name}: no bound recorded for {metric} (measured now {got[metric]:.4g})"
        assert got[metric] <= bound, (f"{case.name}: {metric} = {got[metric]:.4g} exceeds its bound {bound} "
                                      f"(measured {measured} when stored)")


def test_stored_references_are_where_the_reference_lookup_reads():
    from groundtruth.reference import STORED
    assert STORE.resolve() == STORED.resolve()
