#version 430
// The view pass (paper §4.2, [5]): one camera-facing billboard per metaball, an instanced quad bounding the
// image of its sphere (the tangent cone from the eye), or the whole screen when the eye is in or near it.
#include "camera.glsl"
in vec4 in_centre_q;     // centre (km), centre density q
in vec4 in_source_r;     // source term S (W km⁻² sr⁻¹, RGB), radius R (km)
flat out vec3 v_rel;
flat out float v_q;
flat out float v_radius;
flat out vec3 v_source;
void main() {
    int corner = gl_VertexID & 3;
    vec2 sgn = vec2((corner & 1) == 0 ? -1.0 : 1.0, (corner & 2) == 0 ? -1.0 : 1.0);
    vec3 rel = in_centre_q.xyz - cam_eye;
    float R = in_source_r.w;
    v_rel = rel; v_q = in_centre_q.w; v_radius = R; v_source = in_source_r.xyz;
    float d = length(rel);
    float hs = d > R * 1.05 ? R * d / sqrt(d * d - R * R) : 0.0;
    if (hs == 0.0 || dot(rel, cam_forward) - 1.4143 * hs <= 1e-4) {
        gl_Position = vec4(sgn, 0.0, 1.0);
        return;
    }
    vec3 n = rel / d;
    vec3 e1 = cross(n, cam_up);
    e1 = dot(e1, e1) > 1e-8 ? normalize(e1) : cam_right;
    vec3 e2 = cross(e1, n);
    vec3 p = rel + hs * (sgn.x * e1 + sgn.y * e2);
    gl_Position = vec4(dot(p, cam_right) / (cam_tan_half * cam_aspect), dot(p, cam_up) / cam_tan_half, 0.0,
                       dot(p, cam_forward));
}
