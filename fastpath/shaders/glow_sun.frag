#version 430
// Density-independent glow (fastpath.glow_sun): v·I_l = 2 e^{−σ_t d} Σ_k c_k Ĝ_k(σ_t v, ξ_a), whole ray, no T.
#ifndef K_MAX
#define K_MAX 12
#endif
#ifndef V_MIN
#define V_MIN 1e-7
#endif
#include "camera.glsl"
layout(std430, binding = 0) readonly buffer LightPos { vec4 light_pos[]; };
layout(std430, binding = 1) readonly buffer LightPow { vec4 light_pow[]; };
uniform int n_lights;
uniform vec3 sigma_t;
uniform float coeffs[3 * (K_MAX + 1)];  // c_k(λ): channel-major
uniform sampler2D G;                    // R32F, width n_a, height n_xi · (K + 1): layer k at rows k · n_xi …
uniform int n_xi;
out vec4 frag;

float G_at(int k, float fxi, float fa, int n_a) {
    int i = min(int(floor(fxi)), n_xi - 2);
    int j = min(int(floor(fa)), n_a - 2);
    float s = fxi - float(i), t = fa - float(j);
    int r = k * n_xi + i;
    float g00 = texelFetch(G, ivec2(j, r), 0).r, g01 = texelFetch(G, ivec2(j + 1, r), 0).r;
    float g10 = texelFetch(G, ivec2(j, r + 1), 0).r, g11 = texelFetch(G, ivec2(j + 1, r + 1), 0).r;
    return (1.0 - s) * ((1.0 - t) * g00 + t * g01) + s * ((1.0 - t) * g10 + t * g11);
}

void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
    int n_a = textureSize(G, 0).x;
    vec3 acc = vec3(0.0);
    for (int k = 0; k < n_lights; ++k) {
        vec3 rel = light_pos[k].xyz - cam_eye;
        float dist = length(rel);
        float u = -dot(e, rel);
        float v = max(length(cross(e, rel)), V_MIN);
        float xi_a = 0.78539816 + 0.5 * atan(u, v);
        float fxi = clamp(xi_a / 1.5707963 * float(n_xi - 1), 0.0, float(n_xi - 1));
        for (int c = 0; c < 3; ++c) {
            float A = sigma_t[c] * v;
            float fa = clamp(A / (1.0 + A) * float(n_a), 0.0, float(n_a - 1));
            float sum = 0.0;
            for (int q = 0; q <= K_MAX; ++q)
                sum += coeffs[c * (K_MAX + 1) + q] * G_at(q, fxi, fa, n_a);
            acc[c] += light_pow[k][c] * 2.0 * exp(-sigma_t[c] * dist) * sum / ((1.0 + A) * v);
        }
    }
    frag = vec4(acc, 1.0);
}
