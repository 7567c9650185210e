#version 430
// The ground (fastpath.ground): per pixel, the camera ray's hit on the square z = ground_h, |x|, |y| ≤ extent,
// and its Lambertian radiance e^{−σ_t t_g} (ρ_g / π) Σ_k I_k v_k max(cos θ_k, 0) e^{−σ_t r_k} / r_k².
#include "camera.glsl"
#include "air_box.glsl"
layout(std430, binding = 0) readonly buffer LightPos { vec4 light_pos[]; };
layout(std430, binding = 1) readonly buffer LightPow { vec4 light_pow[]; };  // I_k · v_k (the cloud's share)
uniform int n_lights;
uniform float ground_h;
uniform float extent;
uniform vec3 albedo;
uniform vec3 sigma_t;
uniform int has_atm;   // a bounded atmosphere: the sun's (ρ_g / π) cos θ_s E_s(x) and the sky's ρ_g L_sky e^{−σ ℓ_up}
uniform vec3 sun_dir;
uniform vec3 sun_E;
uniform vec3 sky;
out vec4 frag;

void main() {
    vec3 e = camera_ray(gl_FragCoord.xy);
    frag = vec4(0.0);
    if (e.z >= 0.0) return;
    float tg = (ground_h - cam_eye.z) / e.z;
    vec3 x = cam_eye + tg * e;
    if (tg <= 0.0 || abs(x.x) > extent || abs(x.y) > extent) return;
    vec3 acc = vec3(0.0);
    for (int k = 0; k < n_lights; ++k) {
        vec3 rel = light_pos[k].xyz - x;
        float r2 = max(dot(rel, rel), 1e-12);
        float r = sqrt(r2);
        float c = rel.z / r;
        if (c > 0.0) acc += light_pow[k].rgb * (c / r2) * exp(-sigma_t * r);
    }
    if (has_atm != 0) {
        acc += sun_E * max(sun_dir.z, 0.0) * exp(-sigma_t * exit_dist(x, sun_dir));
        acc += 3.141592653589793 * sky * exp(-sigma_t * exit_dist(x, vec3(0.0, 0.0, 1.0)));
    }
    frag = vec4(acc * albedo * (0.3183098861837907 * exp(-sigma_t * tg)), 1.0);
}
