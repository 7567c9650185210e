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
#ifndef CLOUD_SCALE
#define CLOUD_SCALE 1   // the cloud's textures have CLOUD_SCALE× this target's resolution (a coarse glow pass)
#endif
flat in vec3 g_rel;
flat in vec3 g_power;
out vec4 frag;
#if CLOUD_SPLIT
uniform sampler2D cloud_colour;   // alpha: the cloud's transmittance along the pixel ray
uniform sampler2D cloud_depth;    // r: Σ d_j (T before j − T after j), km
#endif
void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
#if CLOUD_SPLIT
    ivec2 px = min(ivec2(gl_FragCoord.xy) * CLOUD_SCALE + CLOUD_SCALE / 2, textureSize(cloud_colour, 0) - 1);
    float Tc = texelFetch(cloud_colour, px, 0).a;
    float D = texelFetch(cloud_depth, px, 0).r;
    if (Tc > 0.999999) {
        frag = vec4(glow_term(e, g_rel, g_power), 0.0);
    } else {
        // [0, t̄) + T_c [t̄, ∞) = the whole glow − (1 − T_c) × the glow beyond t̄ (one more lookup)
        float tbar = D / (1.0 - Tc);
        frag = vec4(glow_term(e, g_rel, g_power) - (1.0 - Tc) * glow_beyond(e, g_rel, g_power, tbar), 0.0);
    }
#else
    frag = vec4(glow_term(e, g_rel, g_power), 0.0);
#endif
}
