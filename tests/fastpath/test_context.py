"""The GL context factory."""

import pytest

from fastpath.context import GLContextError, create_context, nvidia_present, renderer_info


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
