"""The rendering backends the set-up installs are really there and work."""

import numpy as np


def test_gl_context_is_opengl_43_or_newer(gl_ctx):
    major, minor = gl_ctx.version_code // 100, (gl_ctx.version_code // 10) % 10
    assert (major, minor) >= (4, 3), gl_ctx.info["GL_VERSION"]
    assert gl_ctx.info["GL_RENDERER"]


def test_gl_float32_target_blends_additively(gl_ctx):
    """The fast path accumulates light in float32 targets with additive blending."""
    import moderngl
    tex = gl_ctx.texture((4, 4), 4, dtype="f4")
    fbo = gl_ctx.framebuffer(color_attachments=[tex])
    fbo.use()
    fbo.clear(0.25, 0.0, 0.0, 0.0)
    prog = gl_ctx.program(
        vertex_shader="#version 430\nin vec2 p; void main(){ gl_Position = vec4(p, 0, 1); }",
        fragment_shader="#version 430\nout vec4 c; void main(){ c = vec4(1.5, 0, 0, 0); }")
    vbo = gl_ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], dtype="f4"))
    vao = gl_ctx.vertex_array(prog, [(vbo, "2f", "p")])
    gl_ctx.enable(moderngl.BLEND)
    gl_ctx.blend_func = moderngl.ONE, moderngl.ONE
    vao.render(moderngl.TRIANGLES)
    vao.render(moderngl.TRIANGLES)
    gl_ctx.disable(moderngl.BLEND)
    out = np.frombuffer(tex.read(), dtype="f4").reshape(4, 4, 4)
    np.testing.assert_allclose(out[..., 0], 3.25)
    for obj in (vao, vbo, prog, fbo, tex):
        obj.release()


def test_mitsuba_renders(mitsuba_variant):
    import mitsuba as mi
    s = mi.load_dict({"type": "scene", "integrator": {"type": "path"},
                      "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 4, "height": 4}},
                      "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.5}}})
    img = np.asarray(mi.render(s, spp=4))
    np.testing.assert_allclose(img[..., :3], 0.5, rtol=1e-5)
