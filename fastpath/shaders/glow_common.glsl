// One source's term of Eq. (6): I_k I_l(u_{p,k}, v_{p,k}), with I_l = J / v from the table of J = v · I_l.
#ifndef V_MIN
#define V_MIN 1e-7
#endif
#ifndef QUADRATIC_V
#define QUADRATIC_V 0
#endif
#ifndef GEOMETRIC
#define GEOMETRIC 0
#endif
#ifndef GEOMETRIC_A
#define GEOMETRIC_A 5.0
#endif
uniform float T;
uniform vec3 sigma_t;
uniform vec3 decay;       // κ: the table holds J e^{κ d} (fastpath.paper.glow_table.GlowTable.decay)
uniform sampler2D table;  // RGBA32F (n_u, n_v); read with texelFetch and interpolated here in float32

// J e^{κ d} at (u, v), bilinear between nodes; table_J multiplies by e^{−κ d}, which glow_term and
// glow_beyond fold into the attenuation they already exponentiate.
vec3 table_scaled(float u, float v) {
    ivec2 n = textureSize(table, 0);
#if GEOMETRIC
    // u = T sinh(a x) / sinh(a), x ∈ [−1, 1]; v = T sinh(a y) / sinh(a), y ∈ [0, 1] (fastpath.paper.glow_table)
    float s_a = sinh(GEOMETRIC_A);
    float fu = clamp((asinh(clamp(u / T, -1.0, 1.0) * s_a) / GEOMETRIC_A + 1.0) * 0.5 * float(n.x - 1),
                     0.0, float(n.x - 1));
    float x = asinh(clamp(v / T, 0.0, 1.0) * s_a) / GEOMETRIC_A;
#else
    float fu = clamp((u + T) / (2.0 * T) * float(n.x - 1), 0.0, float(n.x - 1));
    float x = clamp(v / T, 0.0, 1.0);
#if QUADRATIC_V
    x = sqrt(x);
#endif
#endif
    float fv = clamp(x * float(n.y - 1), 0.0, float(n.y - 1));
    int iu = min(int(floor(fu)), n.x - 2);
    int iv = min(int(floor(fv)), n.y - 2);
    float au = fu - float(iu);
    float av = fv - float(iv);
    vec3 j00 = texelFetch(table, ivec2(iu, iv), 0).rgb;
    vec3 j10 = texelFetch(table, ivec2(iu + 1, iv), 0).rgb;
    vec3 j01 = texelFetch(table, ivec2(iu, iv + 1), 0).rgb;
    vec3 j11 = texelFetch(table, ivec2(iu + 1, iv + 1), 0).rgb;
    return (1.0 - av) * ((1.0 - au) * j00 + au * j10) + av * ((1.0 - au) * j01 + au * j11);
}

vec3 table_J(float u, float v) {
    return table_scaled(u, v) * exp(-decay * sqrt(u * u + v * v));
}

vec3 glow_term(vec3 e, vec3 rel, vec3 power) {
    float u = -dot(e, rel);               // Eq. (7): u = −d_k (g_k · e_p)
    float v = length(cross(e, rel));      // Eq. (7), without the cancellation of √(d² − u²)
    if (v >= T) return vec3(0.0);
    float uc = max(u, -T);
    // air between the eye and the window |u| ≤ T, and the table's e^{−κ d}
    vec3 att = exp(-(uc - u) * sigma_t - decay * sqrt(uc * uc + v * v));
    return power * att * table_scaled(uc, v) / max(v, V_MIN);
}

// The glow of one source from eye-ray distances beyond ta only: with u = u_eye + t and the table's
// I_l(u') the integral from u' to T seen from u', the window's part beyond a = u_eye + ta (clamped to
// [−T, T]) seen from the eye is e^{−σ(a − u_eye)} I_l(a) (zero at a = T).
vec3 glow_beyond(vec3 e, vec3 rel, vec3 power, float ta) {
    float u = -dot(e, rel);
    float v = length(cross(e, rel));
    if (v >= T) return vec3(0.0);
    float a = clamp(u + ta, -T, T);
    if (a >= T) return vec3(0.0);
    return power * exp(-(a - u) * sigma_t - decay * sqrt(a * a + v * v)) * table_scaled(a, v) / max(v, V_MIN);
}

// fastpath.paper.glow.exitant_profile_factor (its NumPy oracle): the ray's mean of the exitant profile
// f(c) = 2c (1 + 3c/2), c = n·ω > 0, of a virtual source on cloud faces of outward normal n, over the sweep
// ω(θ') = cos θ' ŵ + sin θ' e of the directions from the source to the ray's points.
float exitant_profile(vec3 e, vec3 rel, vec3 n) {
    vec3 w = dot(e, rel) * e - rel;
    float v = length(w);
    float A = v > 1e-9 ? dot(n, w) / v : 0.0;
    float B = dot(n, e);
    float R = sqrt(A * A + B * B);
    if (R <= 1e-9) return 0.0;
    float phi = atan(B, A);
    float lo = max(-1.5707963, -1.5707963 - phi);
    float hi = min(1.5707963, 1.5707963 - phi);
    if (hi <= lo) return 0.0;
    float F = 2.0 * R * (sin(hi) - sin(lo)) + 3.0 * R * R * (0.5 * (hi - lo) + 0.25 * (sin(2.0 * hi) - sin(2.0 * lo)));
    return F / 3.14159265;
}
