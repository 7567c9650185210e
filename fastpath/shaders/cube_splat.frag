#version 430
// Optical depth κ q ∫ f dl through one metaball along this texel's ray from the source, restricted to
// the distances [v_shell.x, v_shell.y) of this layer's shell (the billboard texture gives the cumulative
// density along the chord), and its first moment in distance (for the reading inside a shell).
#include "cube_faces.glsl"
#include "chord.glsl"
uniform float kappa;
flat in vec3 v_rel;
flat in float v_q;
flat in float v_radius;
flat in vec2 v_shell;
flat in int v_face;
in vec2 v_uv;
out vec2 moments;
void main() {
    vec3 d = normalize(FACE_FWD[v_face] + v_uv.x * FACE_RIGHT[v_face] + v_uv.y * FACE_UP[v_face]);
    float t = dot(v_rel, d);                       // distance of the closest approach along the ray
    float b2 = max(dot(v_rel, v_rel) - t * t, 0.0);
    float R = v_radius;
    float beta = sqrt(b2) / R;
    if (beta >= 1.0) discard;
    float w = sqrt(1.0 - beta * beta) * R;
    // the chord [t − w, t + w] clipped to the shell and to l ≥ 0 (the ray starts at the source)
    float l0 = max(max(v_shell.x, 0.0), t - w), l1 = min(v_shell.y, t + w);
    if (l1 <= l0) discard;
    float tau = kappa * v_q * R * chord_part(beta, (l0 - t) / R, (l1 - t) / R);
    moments = vec2(tau, tau * 0.5 * (l0 + l1));
}
