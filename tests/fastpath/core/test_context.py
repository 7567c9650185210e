"""The GL context factory."""

import pytest

from fastpath.core.context import GLContextError, create_context, make_current, nvidia_present, renderer_info


def test_context_reports_its_renderer(gl_ctx):
    info = renderer_info(gl_ctx)
    assert set(info) == {"GL_RENDERER", "GL_VENDOR", "GL_VERSION"} and info["GL_RENDERER"]


@pytest.mark.skipif(nvidia_present(), reason="this machine has an NVIDIA driver")
def test_asking_for_a_gpu_without_one_is_an_error():
    with pytest.raises(GLContextError, match="NVIDIA"):
        create_context("gpu")


def test_bad_device_name():
    with pytest.raises(GLContextError, match="'auto', 'gpu' or 'cpu'"):
        create_context("tpu")


def test_a_renderer_draws_in_its_own_context_after_another_was_made(gl_ctx, tiny_storm):
    """figures runs the flight's renderer between two of its own frames: the second frame must not reach the
    other context's objects (it did, and failed with GL_INVALID_OPERATION on the coarse glow's program, which
    only the first context had)."""
    import scene
    from fastpath.renderer import FastRenderer
    first = FastRenderer(gl_ctx)
    ms = scene.with_fastpath(tiny_storm, multiple_scattering=scene.multiple_scattering_model("diffusion"))
    a = first.render(ms, 24, 18).layers["view"]
    other = create_context()
    try:
        FastRenderer(other).render(tiny_storm, 20, 16)
        b = first.render(ms, 24, 18).layers["view"]
    finally:
        # the other context stays alive: releasing it here broke gl_ctx for the tests after this one
        # (GL_INVALID_VALUE in their compute dispatches; measured, the cause inside glcontext's EGL release unread)
        make_current(gl_ctx)  # for the tests after this one, which call gl_ctx directly
    assert b.max() > 0
    import numpy as np
    np.testing.assert_array_equal(a, b)
