#version 430
// A lightning segment as a screen-space quad of its width in pixels (paper §3: OpenGL line drawing;
// core-profile GL has no wide lines). Segments are clipped at the near plane in camera space.
#include "camera.glsl"
layout(lines) in;
layout(triangle_strip, max_vertices = 4) out;
in vec3 v_pos[];
in vec3 v_intensity[];
in float v_width[];
out vec3 g_intensity;
out float g_width;
noperspective out float g_inv_depth;  // 1/z is linear in screen space: exact depth per fragment

const float NEAR = 1e-4;

void main() {
    vec3 a = v_pos[0] - cam_eye;
    vec3 b = v_pos[1] - cam_eye;
    float za = dot(a, cam_forward);
    float zb = dot(b, cam_forward);
    if (za < NEAR && zb < NEAR) return;
    if (za < NEAR) { a = mix(a, b, (NEAR - za) / (zb - za)); za = NEAR; }
    if (zb < NEAR) { b = mix(b, a, (NEAR - zb) / (za - zb)); zb = NEAR; }
    vec2 na = vec2(dot(a, cam_right) / (za * cam_tan_half * cam_aspect), dot(a, cam_up) / (za * cam_tan_half));
    vec2 nb = vec2(dot(b, cam_right) / (zb * cam_tan_half * cam_aspect), dot(b, cam_up) / (zb * cam_tan_half));
    vec2 sa = (na * 0.5 + 0.5) * cam_size;
    vec2 sb = (nb * 0.5 + 0.5) * cam_size;
    vec2 dir = sb - sa;
    dir = length(dir) > 1e-6 ? normalize(dir) : vec2(1.0, 0.0);
    vec2 off = vec2(-dir.y, dir.x) * 0.5 * v_width[0] / cam_size * 2.0;  // half width, in NDC
    g_intensity = v_intensity[0];
    g_width = v_width[0];
    g_inv_depth = 1.0 / za; gl_Position = vec4(na + off, 0.0, 1.0); EmitVertex();
    g_inv_depth = 1.0 / za; gl_Position = vec4(na - off, 0.0, 1.0); EmitVertex();
    g_inv_depth = 1.0 / zb; gl_Position = vec4(nb + off, 0.0, 1.0); EmitVertex();
    g_inv_depth = 1.0 / zb; gl_Position = vec4(nb - off, 0.0, 1.0); EmitVertex();
    EndPrimitive();
}
