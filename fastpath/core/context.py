"""The headless OpenGL context: NVIDIA's EGL device on a GPU machine, Mesa llvmpipe otherwise.

``moderngl.create_standalone_context(backend="egl", require=430)`` takes EGL
device 0, and Mesa's software device can be listed before a GPU and be taken
silently. So on a machine with an NVIDIA driver every EGL device is tried and
the one whose ``GL_RENDERER`` names NVIDIA is kept; ``device="gpu"`` makes a
missing GPU an error instead of a fallback, ``device="cpu"`` asks for llvmpipe,
and ``TESTBED_GL_DEVICE=<index>`` pins an EGL device index. Every result's
sidecar records :func:`renderer_info`.
"""

from __future__ import annotations

import os
from pathlib import Path

import moderngl

INSTALL_HINT = ("headless OpenGL needs EGL with OpenGL >= 4.3: on Debian, apt-get install libegl1 libegl-mesa0 "
                "libgl1-mesa-dri libgbm1 (bash scripts/setup.sh does this); on an NVIDIA machine the driver's "
                "libEGL_nvidia")


class GLContextError(RuntimeError):
    """No usable OpenGL 4.3 context (the message says what to install)."""


def nvidia_present() -> bool:
    return Path("/proc/driver/nvidia/version").exists() or Path("/dev/nvidia0").exists()


def _create(index: int | None) -> moderngl.Context:
    kw = {"backend": "egl", "require": 430}
    if index is not None:
        kw["device_index"] = index
    return moderngl.create_standalone_context(**kw)


def create_context(device: str = "auto") -> moderngl.Context:
    """A standalone OpenGL ≥ 4.3 context; ``device`` is 'auto', 'gpu' or 'cpu'."""
    if device not in ("auto", "gpu", "cpu"):
        raise GLContextError(f"device {device!r}: must be 'auto', 'gpu' or 'cpu'")
    pinned = os.environ.get("TESTBED_GL_DEVICE")
    errors = []
    if pinned is not None:
        try:
            return _create(int(pinned))
        except Exception as e:  # noqa: BLE001 - glcontext raises bare Exception
            raise GLContextError(f"EGL device TESTBED_GL_DEVICE={pinned} failed: {e}; {INSTALL_HINT}") from None
    if device in ("auto", "gpu") and nvidia_present():
        for index in range(16):
            try:
                ctx = _create(index)
            except Exception as e:  # noqa: BLE001
                errors.append(str(e))
                break
            if "nvidia" in ctx.info["GL_RENDERER"].lower():
                return ctx
            ctx.release()
    if device == "gpu":
        raise GLContextError("device 'gpu' asked for an NVIDIA EGL device, but none was found"
                             + (f" ({errors[-1]})" if errors else "") + "; use device 'cpu' or 'auto' for llvmpipe")
    try:
        ctx = _create(None)
    except Exception as e:  # noqa: BLE001
        raise GLContextError(f"could not create an OpenGL 4.3 context over EGL ({e}); {INSTALL_HINT}") from None
    if device == "cpu" and "llvmpipe" not in ctx.info["GL_RENDERER"].lower():
        for index in range(1, 16):
            try:
                other = _create(index)
            except Exception:  # noqa: BLE001
                break
            if "llvmpipe" in other.info["GL_RENDERER"].lower():
                ctx.release()
                return other
            other.release()
    return ctx


def renderer_info(ctx: moderngl.Context) -> dict[str, str]:
    """What rendered: for sidecars."""
    return {k: ctx.info[k] for k in ("GL_RENDERER", "GL_VENDOR", "GL_VERSION")}


def make_current(ctx: moderngl.Context) -> None:
    """Make ``ctx`` the thread's current context (several may live in one process: figures runs the flight's
    renderer between frames of its own, and GL calls go to whichever context is current).

    moderngl has no make-current call: entering a context makes it current, and glcontext keeps the one it
    replaced in a single slot per context for ``__exit__`` to restore. That slot is why this never exits:
    nested ``with`` blocks on one context would restore a stale, possibly released, context.
    """
    ctx.__enter__()
