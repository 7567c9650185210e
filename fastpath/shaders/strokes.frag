#version 430
// Radiance of a channel of linear intensity I (W sr⁻¹ km⁻¹) drawn w pixels wide at depth z:
// L = I exp(−σ_t r) / (w · 2 z tan(fov/2) / H)  (W km⁻² sr⁻¹), attenuated by the air over its distance r.
#include "camera.glsl"
uniform vec3 sigma_t;
in vec3 g_intensity;
in float g_width;
noperspective in float g_inv_depth;
out vec4 frag;
void main() {
    float z = 1.0 / g_inv_depth;
    float r = z / dot(camera_ray(gl_FragCoord.xy), cam_forward);  // distance to the line at this pixel
    float pixel_km = 2.0 * z * cam_tan_half / cam_size.y;
    frag = vec4(g_intensity * exp(-sigma_t * r) / (g_width * pixel_km), 1.0);
}
