#version 430
// The glow pass (paper §4.1), full-screen form: per pixel, the sum over all sources (Eqs. 6–7).
#include "camera.glsl"
#include "glow_common.glsl"

layout(std430, binding = 0) readonly buffer LightPos { vec4 light_pos[]; };
layout(std430, binding = 1) readonly buffer LightPow { vec4 light_pow[]; };
uniform int n_lights;
out vec4 frag;

void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
    vec3 acc = vec3(0.0);
    for (int k = 0; k < n_lights; ++k)
        acc += glow_term(e, light_pos[k].xyz - cam_eye, light_pow[k].rgb);
    frag = vec4(acc, 1.0);
}
