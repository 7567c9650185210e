"""GLSL sources from ``fastpath/shaders/*.glsl`` (package data) and a program cache.

* ``#version`` stays on line 1; ``#define NAME VALUE`` lines for the
  tunables passed from Python are inserted right after it (a shader declares
  defaults with ``#ifndef NAME / #define NAME … / #endif``).
* ``#include "file.glsl"`` is resolved recursively with a cycle guard.
* Programs are cached per context by (files, defines); compile and link
  errors raise :class:`ShaderError` with the driver's log, never swallowed.
"""

from __future__ import annotations

import re
from importlib import resources

import moderngl

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)
_cache: dict[tuple, moderngl.Program] = {}


class ShaderError(RuntimeError):
    """A shader failed to load, compile or link."""


def read_source(name: str) -> str:
    try:
        return (resources.files("fastpath") / "shaders" / name).read_text()
    except FileNotFoundError:
        raise ShaderError(f"no shader fastpath/shaders/{name}") from None


def _expand(name: str, stack: tuple[str, ...]) -> str:
    if name in stack:
        raise ShaderError(f"#include cycle: {' -> '.join(stack + (name,))}")
    text = read_source(name)
    return _INCLUDE.sub(lambda m: _expand(m.group(1), stack + (name,)), text)


def preprocess(name: str, defines: dict[str, object] | None = None) -> str:
    """The full source of shader ``name`` with includes resolved and ``defines`` after ``#version``."""
    text = _expand(name, ())
    lines = text.split("\n")
    if not lines[0].startswith("#version"):
        raise ShaderError(f"{name}: #version must be on line 1")
    extra = [f"#define {k} {v}" for k, v in sorted((defines or {}).items())]
    return "\n".join([lines[0], *extra, "#line 2", *lines[1:]])


def program(ctx: moderngl.Context, *, vertex: str | None = None, fragment: str | None = None,
            geometry: str | None = None, compute: str | None = None,
            defines: dict[str, object] | None = None):
    """A cached program (or compute shader) built from the named files with ``defines``."""
    key = (id(ctx), vertex, fragment, geometry, compute, tuple(sorted((defines or {}).items())))
    if key in _cache:
        return _cache[key]
    try:
        if compute is not None:
            prog = ctx.compute_shader(preprocess(compute, defines))
        else:
            prog = ctx.program(vertex_shader=preprocess(vertex, defines),
                               fragment_shader=preprocess(fragment, defines) if fragment else None,
                               geometry_shader=preprocess(geometry, defines) if geometry else None)
    except moderngl.Error as e:
        raise ShaderError(f"{vertex or compute}/{fragment}/{geometry}: {e}") from None
    _cache[key] = prog
    return prog


def release_cache(ctx: moderngl.Context) -> None:
    """Drop the cached programs of ``ctx`` (call before releasing the context)."""
    for key in [k for k in _cache if k[0] == id(ctx)]:
        _cache.pop(key).release()
