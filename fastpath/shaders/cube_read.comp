#version 430
// Read the optical depth from the source to each metaball's centre off the layered cube (paper §4.2:
// "the pixel value corresponding to the centre of the metaball is read back"). Shells nearer than the
// centre count fully. In the centre's own shell [a, b) the deposit m0 with mean distance μ = m1/m0 is
// modelled as a non-negative linear density on [a, b) with that mass and mean (μ clamped to the range
// such densities reach), integrated up to the centre.
#include "cube_faces.glsl"
#ifndef SHELLS
#define SHELLS 32
#endif
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Nodes { vec4 nodes[]; };    // centre − source, radius
layout(std430, binding = 2) writeonly buffer Tau { float taus[]; };
uniform sampler2DArray layers;
uniform int n_nodes;
uniform int out_offset;
uniform float guard;
uniform float r0;
uniform float dr;
void main() {
    int j = int(gl_GlobalInvocationID.x);
    if (j >= n_nodes) return;
    vec3 p = nodes[j].xyz;
    float r = length(p);
    vec3 d = r > 0.0 ? p / r : vec3(0.0, 0.0, 1.0);
    int f = dominant_face(d);
    vec2 uv = vec2(dot(d, FACE_RIGHT[f]), dot(d, FACE_UP[f])) / dot(d, FACE_FWD[f]);
    vec2 tc = uv / guard * 0.5 + 0.5;
    float x = max((r - r0) / dr, 0.0);
    int s = min(int(x), SHELLS - 1);
    float tau = 0.0;
    for (int k = 0; k < s; ++k) tau += texture(layers, vec3(tc, float(f * SHELLS + k))).r;
    vec2 m = texture(layers, vec3(tc, float(f * SHELLS + s))).rg;
    if (m.x > 0.0) {
        // linear density ρ(y) = m0 (1 + c (2y − 1)) on y ∈ [0, 1): mean y = 1/2 + c/6, c ∈ [−1, 1]
        float a = r0 + float(s) * dr;
        float ymu = clamp((m.y / m.x - a) / dr, 1.0 / 3.0, 2.0 / 3.0);
        float c = 6.0 * (ymu - 0.5);
        float y = clamp((r - a) / dr, 0.0, 1.0);
        tau += m.x * (y + c * (y * y - y));
    }
    taus[out_offset + j] = tau;
}
