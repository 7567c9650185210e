#version 430
// A source contributes only to pixels whose ray passes within v < T of it: the cone of half-angle
// asin(T / d) around its direction. Emit a quad bounding that cone's image (16 boundary rays,
// widened by 1/cos(π/16) for the polygon-to-ellipse gap), or the whole screen when the eye is
// within T of the source or the cone reaches behind the eye.
#include "camera.glsl"
#ifndef DIRECT_SHADOW
#define DIRECT_SHADOW 0
#endif
uniform float T;
layout(points) in;
layout(triangle_strip, max_vertices = 4) out;
in vec3 v_pos[];
in vec3 v_power[];
flat out vec3 g_rel;
flat out vec3 g_power;
#ifndef LAYERED
#define LAYERED 0   // 1: each source to its layer of the target, index − layer_base (glow_shadow.frag)
#endif
#if DIRECT_SHADOW
in float v_shadow[];
flat out float g_shadow;
#if LAYERED
uniform float layer_base;
#define SET_FLAT g_rel = v_pos[0] - cam_eye; g_power = v_power[0]; g_shadow = v_shadow[0]; \
    gl_Layer = int(v_shadow[0] - layer_base + 0.5)
#else
#define SET_FLAT g_rel = v_pos[0] - cam_eye; g_power = v_power[0]; g_shadow = v_shadow[0]
#endif
#else
#ifndef EXITANT_PROFILE
#define EXITANT_PROFILE 0
#endif
#if EXITANT_PROFILE  // a virtual source's face normal (glow_common.glsl: exitant_profile)
in vec3 v_normal[];
flat out vec3 g_normal;
#define SET_FLAT g_rel = v_pos[0] - cam_eye; g_power = v_power[0]; g_normal = v_normal[0]
#else
#define SET_FLAT g_rel = v_pos[0] - cam_eye; g_power = v_power[0]
#endif
#endif

void emit_quad(vec2 lo, vec2 hi) {
    SET_FLAT;
    gl_Position = vec4(lo.x, lo.y, 0.0, 1.0); EmitVertex();
    SET_FLAT;
    gl_Position = vec4(hi.x, lo.y, 0.0, 1.0); EmitVertex();
    SET_FLAT;
    gl_Position = vec4(lo.x, hi.y, 0.0, 1.0); EmitVertex();
    SET_FLAT;
    gl_Position = vec4(hi.x, hi.y, 0.0, 1.0); EmitVertex();
    EndPrimitive();
}

void main() {
    vec3 rel = v_pos[0] - cam_eye;
    float d = length(rel);
    if (d <= T * 1.001) { emit_quad(vec2(-1.0), vec2(1.0)); return; }
    vec3 g = rel / d;
    float sa = T / d, ca = sqrt(1.0 - sa * sa);
    vec3 h = abs(g.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    vec3 e1 = normalize(cross(g, h)), e2 = cross(g, e1);
    vec2 lo = vec2(1e30), hi = vec2(-1e30);
    vec2 c = vec2(0.0);
    for (int i = 0; i < 16; ++i) {
        float phi = 6.2831853 * float(i) / 16.0;
        vec3 r = ca * g + sa * (cos(phi) * e1 + sin(phi) * e2);
        float z = dot(r, cam_forward);
        if (z <= 1e-3) { emit_quad(vec2(-1.0), vec2(1.0)); return; }
        vec2 n = vec2(dot(r, cam_right) / (z * cam_tan_half * cam_aspect), dot(r, cam_up) / (z * cam_tan_half));
        lo = min(lo, n); hi = max(hi, n); c += n / 16.0;
    }
    const float widen = 1.0 / 0.98079;  // 1 / cos(π/16)
    lo = c + (lo - c) * widen - 2.0 / cam_size;  // and one pixel of margin
    hi = c + (hi - c) * widen + 2.0 / cam_size;
    if (any(greaterThan(lo, vec2(1.0))) || any(lessThan(hi, vec2(-1.0)))) return;  // off screen
    emit_quad(max(lo, vec2(-1.0)), min(hi, vec2(1.0)));
}
