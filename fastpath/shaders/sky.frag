#version 430
// The sun and the sky in the air (fastpath.sky): per pixel, the midpoint rule over N_STEPS steps of the camera
// ray's air segment [0, t_end) (t_end: the ground or the air box), plus the sky seen through the air.
// CLOUD_SPLIT 1: the cloud attenuates the air behind it, as it does the glow (fastpath.cloud_view): the air
// nearer than its mean extinction depth t̄ arrives whole, the air beyond it and the sky times T_c.
// SUN_SHADOW 1: the sunlight on the air through the cloud's deep shadow map (fastpath.sun_shadow).
// The sky's in-scattering K(z, μ) comes from its table (fastpath.sky_light), bilinear as SkyTable.lookup.
#include "camera.glsl"
#include "air_box.glsl"
#ifndef N_STEPS
#define N_STEPS 64
#endif
uniform vec3 sigma_t;
uniform vec3 sigma_s_r;
uniform vec3 sigma_s_m;
uniform float haze_g;
uniform vec3 sun_dir;
uniform vec3 sun_E;   // E_s,0: 0 without a sun
uniform vec3 sky;     // L_sky
uniform int has_ground;
uniform float ground_h;
uniform float ground_extent;
#ifndef SUN_MS
#define SUN_MS 0
#endif
#if SUN_MS
// the sunlight's orders >= 2, direction-averaged, on N_Z altitude shells (fastpath.sky_transport)
#ifndef N_Z
#define N_Z 64
#endif
uniform vec3 ms_sun[N_Z];
uniform vec2 ms_z;    // the shells' bottom and top, km
vec3 sun_ms(float z) {
    float f = clamp((z - ms_z.x) / (ms_z.y - ms_z.x) * float(N_Z) - 0.5, 0.0, float(N_Z - 1));
    int i = min(int(f), N_Z - 2);
    return mix(ms_sun[i], ms_sun[i + 1], f - float(i));
}
#endif
uniform sampler2D sky_K;   // texel (μ node, z node): K, km⁻¹
uniform vec2 sky_z;        // the table's first and last node altitudes, km
#ifndef SUN_SHADOW
#define SUN_SHADOW 0
#endif
#if SUN_SHADOW
uniform sampler3D sun_tau; // τ_c at the map's nodes, trilinear, clamped to the edges
uniform vec3 sh_u;
uniform vec3 sh_v;
uniform vec3 sh_w;         // −ω_s
uniform vec3 sh_origin;
uniform float sh_h;
// e^{−τ_c(x)}: 0 optical depth outside the map across the light (SunShadowMap.lookup)
float sun_shadow(vec3 x) {
    vec3 r = x - sh_origin;
    vec3 g = vec3(dot(r, sh_u), dot(r, sh_v), dot(r, sh_w)) / sh_h;
    vec3 n = vec3(textureSize(sun_tau, 0));
    // across the light outside the map, or on the sun's side of it (node 0 holds τ = 0): no fetch
    if (g.x < -0.5 || g.x > n.x - 0.5 || g.y < -0.5 || g.y > n.y - 0.5 || g.z <= 0.0) return 1.0;
    return exp(-texture(sun_tau, (clamp(g, vec3(0.0), n - 1.0) + 0.5) / n).r);
}
#endif
#ifndef CLOUD_SPLIT
#define CLOUD_SPLIT 0
#endif
#if CLOUD_SPLIT
uniform sampler2D cloud_colour;   // alpha: the cloud's transmittance along the pixel ray
uniform sampler2D cloud_depth;    // r: Σ d_j (T before j − T after j), km
#endif
out vec4 frag;

// K(z, μ) between the table's nodes: the texture's bilinear filter, node i at texel centre i (clamped at the ends)
vec3 sky_inscatter(float z, float mu) {
    vec2 n = vec2(textureSize(sky_K, 0));
    vec2 f = vec2(clamp((mu + 1.0) * 0.5, 0.0, 1.0), clamp((z - sky_z.x) / (sky_z.y - sky_z.x), 0.0, 1.0)) * (n - 1.0);
    return texture(sky_K, (f + 0.5) / n).rgb;
}

void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
    float te = exit_dist(cam_eye, e);
    float tg = 1e30;
    if (has_ground != 0 && e.z < 0.0) {
        float t = (ground_h - cam_eye.z) / e.z;
        vec3 xg = cam_eye + t * e;
        if (t > 0.0 && abs(xg.x) <= ground_extent && abs(xg.y) <= ground_extent) tg = t;
    }
    float tend = min(te, tg);
    float c = dot(sun_dir, e);
    float den = 1.0 + haze_g * haze_g - 2.0 * haze_g * c;
    // σ_s,R 3/(16π)(1 + cos²) + σ_s,M (1 − g²) / (4π (1 + g² − 2g cos)^{3/2}): Rayleigh and Henyey–Greenstein
    // (scene.optics, the same phase functions both renderers use)
    vec3 sp = sigma_s_r * (0.05968310365946075 * (1.0 + c * c))
            + sigma_s_m * (0.07957747154594767 * (1.0 - haze_g * haze_g) / (den * sqrt(den)));
    float dt = tend / float(N_STEPS);
    float Tc = 1.0;
    float tbar = 1e30;
#if CLOUD_SPLIT
    ivec2 px = min(ivec2(gl_FragCoord.xy), textureSize(cloud_colour, 0) - 1);
    Tc = texelFetch(cloud_colour, px, 0).a;
    if (Tc <= 0.999999) tbar = texelFetch(cloud_depth, px, 0).r / (1.0 - Tc);
    else Tc = 1.0;
#endif
    vec3 acc = vec3(0.0);
    for (int i = 0; i < N_STEPS; ++i) {
        float t = (float(i) + 0.5) * dt;
        // the step's share nearer than t̄ arrives whole, the rest times T_c
        float near = clamp((tbar - float(i) * dt) / dt, 0.0, 1.0);
        vec3 x = cam_eye + t * e;
        vec3 sun = sun_E * exp(-sigma_t * exit_dist(x, sun_dir));
#if SUN_SHADOW
        sun *= sun_shadow(x);
#endif
        vec3 inscatter = sp * sun + sky * sky_inscatter(x.z, e.z);
#if SUN_MS
        inscatter += sun_ms(x.z);
#endif
        acc += (near + (1.0 - near) * Tc) * exp(-sigma_t * t) * inscatter;
    }
    vec3 bg = tg >= te ? Tc * sky * exp(-sigma_t * te) : vec3(0.0);
    frag = vec4(acc * dt + bg, 1.0);
}
