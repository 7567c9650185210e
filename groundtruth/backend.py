"""Choosing and starting the Mitsuba variant: cuda_ad_rgb on a GPU, else llvm_ad_rgb, else scalar_rgb.

Dr.Jit's LLVM backend needs LLVM ≥ 16: on Debian 12's default LLVM 15 its
kernels abort the process ("Cannot select fminimum"), which cannot be caught.
So before Dr.Jit is imported, ``DRJIT_LIBLLVM_PATH`` is pointed at Debian's
``libllvm19`` when it is installed, and after import the loaded version is
checked; an LLVM that is missing or too old raises :class:`BackendError` with
the package to install. A variant that needs a GPU fails clearly when there is
none; nothing falls back silently — ``auto`` is the only choice that picks,
and the sidecar of every render records the variant used.
"""

from __future__ import annotations

import glob
import os

VARIANTS = ("auto", "cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")

_LLVM19 = ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
           "/usr/lib/aarch64-linux-gnu/libLLVM-19.so", "/usr/lib/aarch64-linux-gnu/libLLVM.so.19.1",
           "/usr/lib/llvm-19/lib/libLLVM.so")


class BackendError(RuntimeError):
    """The requested Mitsuba / Dr.Jit backend is not usable on this machine (the message says what to install)."""


def _point_drjit_at_llvm19() -> None:
    if "DRJIT_LIBLLVM_PATH" in os.environ:
        return
    for path in _LLVM19 + tuple(sorted(glob.glob("/usr/lib/*/libLLVM-19*.so*"))):
        if os.path.exists(path):
            os.environ["DRJIT_LIBLLVM_PATH"] = path
            return


_point_drjit_at_llvm19()

import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

_registered: set[str] = set()


def llvm_status() -> tuple[bool, str]:
    """(usable, description) of Dr.Jit's LLVM backend."""
    if not dr.has_backend(dr.JitBackend.LLVM):
        return False, "Dr.Jit found no libLLVM: install Debian's libllvm19 (apt-get install libllvm19)"
    ver = dr.detail.llvm_version()
    if ver[0] < 16:
        return False, (f"Dr.Jit loaded LLVM {'.'.join(map(str, ver))}, whose kernels abort "
                       "('Cannot select fminimum'): install libllvm19 and set DRJIT_LIBLLVM_PATH to it")
    return True, f"LLVM {'.'.join(map(str, ver))}"


def has_cuda() -> bool:
    return bool(dr.has_backend(dr.JitBackend.CUDA))


def resolve_variant(requested: str = "auto") -> str:
    """The variant to use for ``requested`` ('auto' picks), or BackendError."""
    if requested not in VARIANTS:
        raise BackendError(f"variant {requested!r}: must be one of {', '.join(VARIANTS)}")
    llvm_ok, llvm_msg = llvm_status()
    if requested == "auto":
        if has_cuda():
            return "cuda_ad_rgb"
        if llvm_ok:
            return "llvm_ad_rgb"
        return "scalar_rgb"
    if requested == "cuda_ad_rgb" and not has_cuda():
        raise BackendError("cuda_ad_rgb needs an NVIDIA GPU with a CUDA driver; none was found "
                           "(use reference.variant = llvm_ad_rgb on a CPU machine)")
    if requested == "llvm_ad_rgb" and not llvm_ok:
        raise BackendError(llvm_msg)
    return requested


def use_variant(requested: str = "auto") -> str:
    """Set the Mitsuba variant and register this package's plugins for it; returns its name."""
    name = resolve_variant(requested)
    if name not in mi.variants():
        raise BackendError(f"this Mitsuba build lacks variant {name} (it has {', '.join(mi.variants())})")
    mi.set_variant(name)
    if name not in _registered:
        from . import moments, phase
        phase.register()
        moments.register()
        _registered.add(name)
    return name


def describe() -> dict:
    """Versions and backend facts for sidecars."""
    return {"mitsuba": mi.__version__, "drjit": dr.__version__, "variant": mi.variant(),
            "llvm": llvm_status()[1], "cuda": has_cuda()}
