#version 430
// One source's glow over its footprint quad, blended additively (float32 target).
// CLOUD_SPLIT 1: the cloud in front attenuates it (fastpath.cloud_view). Per pixel the cloud's
// transmittance T_c and its mean extinction depth t̄ (the depth where its attenuation happens, from the
// billboard pass) split the ray: the glow nearer than t̄ arrives whole, the glow beyond it times T_c.
#include "camera.glsl"
#include "glow_common.glsl"
#ifndef CLOUD_SPLIT
#define CLOUD_SPLIT 0
#endif
#ifndef DIRECT_SHADOW
#define DIRECT_SHADOW 0   // 1: times the cloud's shadow from the source, V̄ (fastpath.source_shadow)
#endif
#ifndef CLOUD_SCALE
#define CLOUD_SCALE 1   // the cloud's textures have CLOUD_SCALE× this target's resolution (a coarse glow pass)
#endif
#ifndef AIR_BOX
#define AIR_BOX 0   // 1: the air ends at the box [box_lo, box_hi] (a bounded atmosphere): no glow beyond it
#endif
#ifndef GROUND_END
#define GROUND_END 0   // 1: the ray ends at the opaque ground square z = ground_h, |x|, |y| <= ground_extent
#endif
#if AIR_BOX
#include "air_box.glsl"
#endif
#if GROUND_END
uniform float ground_h;
uniform float ground_extent;
#endif
#ifndef EXITANT_PROFILE
#define EXITANT_PROFILE 0   // 1: a virtual source on cloud faces of normal g_normal (glow_common.glsl)
#endif
flat in vec3 g_rel;
flat in vec3 g_power;
#if EXITANT_PROFILE
flat in vec3 g_normal;
#endif
out vec4 frag;
#if DIRECT_SHADOW
// fastpath.source_shadow: the glow × V̄, from the coarse pass of glow_shadow.frag (one layer per source of the
// batch), read bilinearly
flat in float g_shadow;             // the source's index
uniform sampler2DArray vbar_tex;    // R: V̄ at the coarse pixels, layer = index − layer_base
uniform float layer_base;
uniform float vbar_scale;           // fine pixels per coarse pixel
#endif
#if CLOUD_SPLIT
uniform sampler2D cloud_colour;   // alpha: the cloud's transmittance along the pixel ray
uniform sampler2D cloud_depth;    // r: Σ d_j (T before j − T after j), km
#endif
void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
#if DIRECT_SHADOW
    vec2 uv = gl_FragCoord.xy / (vbar_scale * vec2(textureSize(vbar_tex, 0).xy));
    float vbar = texture(vbar_tex, vec3(uv, g_shadow - layer_base)).r;
#define GLOW_ALL(e, r, p) (vbar * glow_term(e, r, p))
#define GLOW_BEYOND(e, r, p, t) (vbar * glow_beyond(e, r, p, t))
#elif EXITANT_PROFILE
    float prof = exitant_profile(e, g_rel, g_normal);
#define GLOW_ALL(e, r, p) (prof * glow_term(e, r, p))
#define GLOW_BEYOND(e, r, p, t) (prof * glow_beyond(e, r, p, t))
#else
#define GLOW_ALL(e, r, p) glow_term(e, r, p)
#define GLOW_BEYOND(e, r, p, t) glow_beyond(e, r, p, t)
#endif
    // G(a), the glow beyond eye distance a: the air's glow is G(0) − G(t_end), t_end where the ray leaves the air
    // or meets the ground
    float tend = 1e30;
#if AIR_BOX
    tend = exit_dist(cam_eye, e);
#endif
#if GROUND_END
    if (e.z < 0.0) {
        float tg = (ground_h - cam_eye.z) / e.z;
        vec3 xg = cam_eye + tg * e;
        if (tg > 0.0 && abs(xg.x) <= ground_extent && abs(xg.y) <= ground_extent) tend = min(tend, tg);
    }
#endif
#if AIR_BOX || GROUND_END
    vec3 g_end = tend < 1e29 ? GLOW_BEYOND(e, g_rel, g_power, tend) : vec3(0.0);
#else
    vec3 g_end = vec3(0.0);
#endif
#if CLOUD_SPLIT
    ivec2 px = min(ivec2(gl_FragCoord.xy) * CLOUD_SCALE + CLOUD_SCALE / 2, textureSize(cloud_colour, 0) - 1);
    float Tc = texelFetch(cloud_colour, px, 0).a;
    float D = texelFetch(cloud_depth, px, 0).r;
    if (Tc > 0.999999) {
        frag = vec4(GLOW_ALL(e, g_rel, g_power) - g_end, 0.0);
    } else {
        // [0, t̄) + T_c [t̄, t_end) = G(0) − (1 − T_c) G(t̄) − T_c G(t_end) (one more lookup; t̄ ≤ t_end)
        float tbar = min(D / (1.0 - Tc), tend);
        frag = vec4(GLOW_ALL(e, g_rel, g_power) - (1.0 - Tc) * GLOW_BEYOND(e, g_rel, g_power, tbar) - Tc * g_end,
                    0.0);
    }
#else
    frag = vec4(GLOW_ALL(e, g_rel, g_power) - g_end, 0.0);
#endif
}
