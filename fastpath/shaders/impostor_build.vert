#version 430
#extension GL_ARB_shader_viewport_layer_array : require
// Impostor textures (paper §4.3, Fig. 4c): the leaf metaballs of an impostor node rendered from the eye
// into the node's layer, with "the billboard of the larger metaball as the screen": a perspective view
// from the eye whose window is the square of the node's tangent cone (centre direction n, half-width s =
// tan of its half-angle). Each leaf is the same camera-facing billboard as in the view pass
// (billboard.vert), drawn as a point sprite (one vertex, about twice as fast as a quad on llvmpipe) whose
// square covers the disc of the leaf's tangent square; billboard.frag with POINT_SPRITE 1 maps the sprite
// coordinate back to the billboard's plane. A sprite is clipped by its centre, which is harmless here: every
// leaf centre of a node lies inside the node's window (the leaves' lattice cell is inside the node's sphere).
#include "camera.glsl"
in vec4 in_centre_q;     // centre (km), centre density q
in vec4 in_source_r;     // source term S (W km⁻² sr⁻¹, RGB), radius R (km)
in vec4 in_frame;        // n (unit, eye → node centre), s
in float in_layer;
uniform vec3 sigma_air;
uniform vec3 imp_up;     // the reference "up" of every impostor's window (the camera spec's up)
uniform float tex_size;  // texels along a layer's side
// the sprite is 2 % larger than the tangent square's image: off the window's axis that image is a little
// elongated (by 1 / cos of the angle, < 0.5 % for the windows of Eq. 13)
const float MARGIN = 1.02;
flat out vec3 v_rel;
flat out float v_q;
flat out float v_radius;
flat out vec3 v_source;
flat out float v_sprite;  // the plane half-width the sprite spans, km
void main() {
    vec3 rel = in_centre_q.xyz - cam_eye;
    float R = in_source_r.w;
    float d = length(rel);
    v_rel = rel; v_q = in_centre_q.w; v_radius = R;
    v_source = in_source_r.xyz * exp(-sigma_air * d);
    float hs = R * d / sqrt(max(d * d - R * R, 1e-30));
    // the impostor's window frame
    vec3 n = in_frame.xyz;
    vec3 f1 = cross(n, imp_up);
    f1 = dot(f1, f1) > 1e-8 ? normalize(f1) : normalize(cross(n, vec3(1.0, 0.0, 0.0)));
    vec3 f2 = cross(f1, n);
    float z = dot(rel, n);
    v_sprite = MARGIN * hs;
    gl_PointSize = MARGIN * hs * tex_size / (z * in_frame.w);
    gl_Layer = int(in_layer);
    gl_Position = vec4(dot(rel, f1) / in_frame.w, dot(rel, f2) / in_frame.w, 0.0, z);
}
