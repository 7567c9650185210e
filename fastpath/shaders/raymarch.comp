#version 430
// Optical depth κ ∫ ρ_c dl from a to b by ray marching the density volume (midpoint rule, trilinear).
// The march stops once τ > TAU_MAX: the transmittance is then below e^−TAU_MAX (≈ 2e-11 for 25), which
// changes no image, and thick clouds would otherwise spend most steps behind that point.
#ifndef TAU_MAX
#define TAU_MAX 25.0
#endif
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer A { vec4 pa[]; };
layout(std430, binding = 1) readonly buffer B { vec4 pb[]; };
layout(std430, binding = 2) writeonly buffer Tau { float taus[]; };
uniform sampler3D density;   // ρ_c at texel centres of the box [box_lo, box_hi]
uniform vec3 box_lo;
uniform vec3 box_hi;
uniform float step_km;
uniform float kappa;
uniform int n_pairs;
uniform int base;      // first pair of this dispatch (dispatches are at most 65535 groups)
void main() {
    int i = base + int(gl_GlobalInvocationID.x);
    if (i >= n_pairs) return;
    vec3 a = pa[i].xyz, b = pb[i].xyz;
    vec3 seg = b - a;
    float L = length(seg);
    float tau = 0.0;
    if (L > 0.0) {
        vec3 dir = seg / L;
        // clip [0, L] to the box (slabs)
        vec3 safe = mix(vec3(1e-12), dir, greaterThan(abs(dir), vec3(1e-12)));
        vec3 inv = 1.0 / safe;
        vec3 t0 = (box_lo - a) * inv, t1 = (box_hi - a) * inv;
        float tn = max(max(max(min(t0.x, t1.x), min(t0.y, t1.y)), min(t0.z, t1.z)), 0.0);
        float tf = min(min(min(max(t0.x, t1.x), max(t0.y, t1.y)), max(t0.z, t1.z)), L);
        if (tf > tn) {
            int n = max(int(ceil((tf - tn) / step_km)), 1);
            float dt = (tf - tn) / float(n);
            vec3 scale = 1.0 / (box_hi - box_lo);
            float sum = 0.0, sum_max = TAU_MAX / (kappa * dt);
            for (int k = 0; k < n && sum < sum_max; ++k) {
                vec3 x = a + dir * (tn + (float(k) + 0.5) * dt);
                sum += texture(density, (x - box_lo) * scale).r;
            }
            tau = kappa * sum * dt;
        }
    }
    taus[i] = tau;
}
