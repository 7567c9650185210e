"""Shared fixtures of the test suite.

Fixtures:

* ``tiny_scene`` / ``fig5_scene`` / ``fig6e_scene`` — the presets
  ``experiments/scenes/tiny.toml``, ``fig5.toml`` and ``fig6e.toml`` (the sunset)
  as :class:`scene.Scene` (session scope).
* ``tiny_storm`` — ``tiny_scene`` resolved by :func:`scene.build_storm`.
* ``require_backends`` — True when a missing backend must fail the run instead
  of skipping it: set by the README's test command (``TESTBED_REQUIRE_BACKENDS=1``,
  and so under ``.ci/run``), whose set-up installs Mesa llvmpipe and LLVM 19.
* ``gl_ctx`` — a headless moderngl context (EGL, OpenGL ≥ 4.3), session scope;
  after every test that uses it, ``ctx.error`` must be ``"GL_NO_ERROR"`` (as in
  moderngl's own conftest).
* ``mitsuba_variant`` — parametrised over the Mitsuba variants this testbed
  renders with (``llvm_ad_rgb``, ``cuda_ad_rgb``); sets the variant and yields
  its name. CUDA without a GPU skips with the reason; a missing ``llvm_ad_rgb``
  fails when ``require_backends``; it also registers this package's plugins.
* ``chromium`` — the path of a headless Chromium (Debian's package, which the set-up installs); skips
  without one, fails when ``require_backends``.

Markers: ``slow`` (deselected by default; ``pytest -m slow`` runs them).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import scene

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "experiments" / "scenes"


@pytest.fixture(scope="session")
def tiny_scene() -> scene.Scene:
    return scene.load(SCENES / "tiny.toml")


@pytest.fixture(scope="session")
def fig5_scene() -> scene.Scene:
    return scene.load(SCENES / "fig5.toml")


@pytest.fixture(scope="session")
def fig6e_scene() -> scene.Scene:
    return scene.load(SCENES / "fig6e.toml")


@pytest.fixture(scope="session")
def tiny_storm(tiny_scene) -> scene.Storm:
    return scene.build_storm(tiny_scene)


@pytest.fixture(scope="session")
def require_backends() -> bool:
    return os.environ.get("TESTBED_REQUIRE_BACKENDS") == "1"


def _missing(what: str, reason: str, required: bool):
    if required:
        pytest.fail(f"{what} is missing but required (TESTBED_REQUIRE_BACKENDS=1): {reason}", pytrace=False)
    pytest.skip(f"{what} unavailable: {reason}")


@pytest.fixture(scope="session")
def _gl_context(require_backends):
    try:
        import moderngl
        ctx = moderngl.create_standalone_context(backend="egl", require=430)
    except Exception as e:  # noqa: BLE001 - any failure to create a context means "no GL here"
        _missing("a headless OpenGL 4.3 context (EGL)", f"{type(e).__name__}: {e}", require_backends)
    yield ctx
    from fastpath.core.programs import release_cache
    release_cache(ctx)
    ctx.release()


@pytest.fixture
def gl_ctx(_gl_context):
    from fastpath.core.context import make_current
    make_current(_gl_context)  # a test may have made another context current (e.g. fastpath.render's own)
    _gl_context.error  # clear a stale error flag left by an earlier failure
    yield _gl_context
    assert _gl_context.error == "GL_NO_ERROR"


MITSUBA_VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb")


@pytest.fixture(params=MITSUBA_VARIANTS)
def mitsuba_variant(request, require_backends):
    name = request.param
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError as e:
        _missing("Mitsuba 3", str(e), require_backends)
    if name.startswith("cuda") and not dr.has_backend(dr.JitBackend.CUDA):
        pytest.skip("cuda_ad_rgb needs an NVIDIA GPU with CUDA; none on this machine")
    if name.startswith("llvm") and not dr.has_backend(dr.JitBackend.LLVM):
        _missing("Dr.Jit's LLVM backend", "libLLVM not found (install Debian's libllvm19)", require_backends)
    if name not in mi.variants():
        _missing(f"Mitsuba variant {name}", f"this build has {mi.variants()}", require_backends)
    from groundtruth.backend import use_variant
    use_variant(name)  # the variant, and this package's plugins registered for it
    yield name


@pytest.fixture(scope="session")
def chromium(require_backends) -> str:
    from experiments.browser import BrowserError, find_chromium
    try:
        import websocket  # noqa: F401
        return find_chromium()
    except (BrowserError, ImportError) as e:
        _missing("Chromium", str(e), require_backends)
