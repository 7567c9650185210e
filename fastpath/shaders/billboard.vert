#version 430
// The view pass (paper §4.2, [5]): one camera-facing billboard per metaball, an instanced quad bounding the
// image of its sphere (the square of the tangent cone from the eye, in the plane through the centre
// perpendicular to the view direction). NEAR_EYE 1 is the program for the metaballs the eye is in or near
// (fastpath.cloud_view.near_eye picks them): a full-screen quad and exact per-pixel rays. Two programs
// rather than a branch: llvmpipe runs both sides of a branch, which doubled the cost of every fragment.
#ifndef NEAR_EYE
#define NEAR_EYE 0
#endif
#include "camera.glsl"
in vec4 in_centre_q;     // centre (km), centre density q
in vec4 in_source_r;     // source term S (W km⁻² sr⁻¹, RGB), radius R (km)
uniform vec3 sigma_air;
flat out vec3 v_rel;
flat out float v_q;
flat out float v_radius;
flat out vec3 v_source;   // S times the air's transmittance from the centre to the eye
out vec2 v_plane;         // the ray's crossing of the billboard's plane, relative to the centre, km
void main() {
    int corner = gl_VertexID & 3;
    vec2 sgn = vec2((corner & 1) == 0 ? -1.0 : 1.0, (corner & 2) == 0 ? -1.0 : 1.0);
    vec3 rel = in_centre_q.xyz - cam_eye;
    float R = in_source_r.w;
    float d = length(rel);
    v_rel = rel; v_q = in_centre_q.w; v_radius = R;
    v_source = in_source_r.xyz * exp(-sigma_air * d);
#if NEAR_EYE
    v_plane = vec2(0.0);
    gl_Position = vec4(sgn, 0.0, 1.0);
#else
    float hs = R * d / sqrt(max(d * d - R * R, 1e-30));
    v_plane = hs * sgn;
    vec3 n = rel / d;
    vec3 e1 = cross(n, cam_up);
    e1 = dot(e1, e1) > 1e-8 ? normalize(e1) : cam_right;
    vec3 e2 = cross(e1, n);
    vec3 p = rel + hs * (sgn.x * e1 + sgn.y * e2);
    gl_Position = vec4(dot(p, cam_right) / (cam_tan_half * cam_aspect), dot(p, cam_up) / cam_tan_half, 0.0,
                       dot(p, cam_forward));
#endif
}
