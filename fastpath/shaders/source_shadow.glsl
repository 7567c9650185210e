// fastpath.beyond.source_shadow: V̄, the mean over a pixel ray's table window of the cloud's transmittance from a
// point source (its shadow map: τ_∞(ω) and the mean extinction distance d̄(ω)), weighted by the table's
// single-scattering glow (the table J of glow_common.glsl, green): its mean at NODES quantiles of that glow.
#ifndef NODES
#define NODES 8      // fastpath.beyond.source_shadow.NODES: points at the glow's quantiles
#endif
#ifndef PIECES
#define PIECES 16    // fastpath.beyond.source_shadow.PIECES: breaks of the glow's distribution, equal in θ
#endif
uniform sampler2DArray shadow;   // RG: τ_∞(ω), d̄(ω) per source layer, octahedral, GL_LINEAR

vec2 octa_encode(vec3 w) {
    vec2 p = w.xy / max(abs(w.x) + abs(w.y) + abs(w.z), 1e-30);
    if (w.z < 0.0) {
        vec2 sgn = vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
        p = (1.0 - abs(p.yx)) * sgn;
    }
    return 0.5 * p + 0.5;
}

float mean_shadow(vec3 e, vec3 rel, float layer) {
    float t0 = dot(e, rel);
    float v = max(length(cross(e, rel)), 1e-7);
    if (v >= T) return 1.0;
    float ua = max(-t0, -T);
    float ta = atan(ua, v), tb = atan(T, v);
    if (tb <= ta) return 1.0;
    float dth = (tb - ta) / float(PIECES);
    // the glow's CDF along the window at PIECES + 1 breaks equal in θ (monotone: a running minimum of G)
    float C[PIECES + 1];
    float g0 = table_J(ua, v).g;
    if (!(g0 > 0.0)) return 1.0;
    float g = g0;
    C[0] = 0.0;
    for (int i = 1; i <= PIECES; ++i) {
        float u = i == PIECES ? T : v * tan(ta + dth * float(i));
        g = i == PIECES ? 0.0 : min(g, exp(-sigma_t.g * (u - ua)) * table_J(u, v).g);
        C[i] = 1.0 - g / g0;
    }
    float sv = 0.0;
    int i = 0;
    for (int j = 0; j < NODES; ++j) {
        float q = (float(j) + 0.5) / float(NODES);
        while (i < PIECES - 1 && C[i + 1] <= q) ++i;
        float a = C[i + 1] > C[i] ? (q - C[i]) / (C[i + 1] - C[i]) : 0.5;
        float th = ta + dth * (float(i) + a);
        vec3 x = (t0 + v * tan(th)) * e - rel;       // the quantile's point, from the source
        float r = length(x);
        vec2 m = texture(shadow, vec3(octa_encode(x / max(r, 1e-30)), layer)).rg;
        sv += r < m.y ? 1.0 : exp(-m.x);
    }
    return sv / float(NODES);
}
