"""Shader loading: #version first, defines, includes with a cycle guard, the program cache, errors raised."""

import pytest

from fastpath.core import programs as shaders
from fastpath.core.programs import ShaderError, preprocess, program


def test_version_stays_first_and_defines_follow():
    src = preprocess("glow.frag", {"V_MIN": "1e-6", "QUADRATIC_V": 1})
    lines = src.splitlines()
    assert lines[0].startswith("#version 430")
    assert lines[1:3] == ["#define QUADRATIC_V 1", "#define V_MIN 1e-6"]
    assert "camera_ray" in src and "#include" not in src


def test_include_cycle_is_detected(monkeypatch):
    files = {"a.glsl": '#version 430\n#include "b.glsl"\n', "b.glsl": '#include "a.glsl"\n'}
    monkeypatch.setattr(shaders, "read_source", lambda name: files[name])
    with pytest.raises(ShaderError, match="cycle: a.glsl -> b.glsl -> a.glsl"):
        preprocess("a.glsl")


def test_missing_version_and_missing_file(monkeypatch):
    with pytest.raises(ShaderError, match="no shader"):
        preprocess("nope.glsl")
    monkeypatch.setattr(shaders, "read_source", lambda name: "void main() {}\n")
    with pytest.raises(ShaderError, match="line 1"):
        preprocess("x.glsl")


def test_programs_are_cached_by_file_and_defines(gl_ctx):
    a = program(gl_ctx, vertex="fullscreen.vert", fragment="glow.frag", defines={"QUADRATIC_V": 0})
    b = program(gl_ctx, vertex="fullscreen.vert", fragment="glow.frag", defines={"QUADRATIC_V": 0})
    c = program(gl_ctx, vertex="fullscreen.vert", fragment="glow.frag", defines={"QUADRATIC_V": 1})
    assert a is b and a is not c


def test_compile_errors_are_raised_with_the_log(gl_ctx, monkeypatch):
    monkeypatch.setattr(shaders, "read_source",
                        lambda name: "#version 430\nout vec4 c;\nvoid main() { c = undefined_thing; }\n")
    with pytest.raises(ShaderError, match="undefined_thing"):
        program(gl_ctx, vertex="bad.vert", fragment="bad.frag")
