// The billboard texture of a metaball (Dobashi et al. 2000): C(β, s) = (1/R) ∫_{−w}^{s R} f(√(b² + u²)/R) du,
// the cumulative density along a line at distance b = βR from the centre, up to u = sR past the closest point
// (w = √(1 − β²)). Texel (i, j) holds β = i/(N−1), s = 2j/(N−1) − 1 (fastpath.paper.cloud_textures).
uniform sampler2D chord_tex;

// ∫ f du (units of R) from u = u0 R to u = u1 R along the line at β; 0 where the line misses the ball.
float chord_part(float beta, float u0, float u1) {
    if (beta >= 1.0 || u1 <= u0) return 0.0;
    vec2 n = vec2(textureSize(chord_tex, 0));
    float x = (beta * (n.x - 1.0) + 0.5) / n.x;
    float y0 = ((clamp(u0, -1.0, 1.0) * 0.5 + 0.5) * (n.y - 1.0) + 0.5) / n.y;
    float y1 = ((clamp(u1, -1.0, 1.0) * 0.5 + 0.5) * (n.y - 1.0) + 0.5) / n.y;
    return texture(chord_tex, vec2(x, y1)).r - texture(chord_tex, vec2(x, y0)).r;
}

// The whole chord at β, C(β, 1) = √(1 − β²) Q(β²) in closed form (fastpath.paper.cloud_textures.chord_polynomial).
// Defined only when the program is built with those #defines.
#ifdef CHORD_Q0
float chord_full(float beta) {
    float s = beta * beta;
    return sqrt(max(1.0 - s, 0.0)) * (CHORD_Q0 + s * (CHORD_Q1 + s * (CHORD_Q2 + s * CHORD_Q3)));
}
#endif
