#version 430
// A metaball's billboard: its cumulative density along this pixel's ray (the billboard texture) gives the
// attenuation ratio α = exp(−κ q ∫f dl) of what lies behind; it adds its scattered light S (1 − α)
// attenuated by the air in front. Blending dst = src + α dst, back to front.
#include "camera.glsl"
#include "chord.glsl"
uniform float kappa;
uniform vec3 sigma_air;
flat in vec3 v_rel;
flat in float v_q;
flat in float v_radius;
flat in vec3 v_source;
out vec4 frag;
void main() {
    vec3 d = camera_ray(gl_FragCoord.xy);
    float t = dot(v_rel, d);
    float b2 = max(dot(v_rel, v_rel) - t * t, 0.0);
    float beta = sqrt(b2) / v_radius;
    if (beta >= 1.0) discard;
    float tau = kappa * v_q * v_radius * chord_part(beta, -t / v_radius, 1.0);   // the chord ahead of the eye
    float alpha = exp(-tau);
    frag = vec4(v_source * (1.0 - alpha) * exp(-sigma_air * max(t, 0.0)), alpha);
}
