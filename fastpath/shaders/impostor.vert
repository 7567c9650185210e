#version 430
// An impostor in the view pass (paper §4.3, Fig. 4a): a camera-facing square at the node's centre with the
// half-width of the window its texture was made with, mapped with that texture. Its window frame uses the
// same reference up as impostor_build.vert, so a texture made from this direction maps back onto itself.
#include "camera.glsl"
in vec4 in_centre_hs;    // node centre (km), half-width of the texture's window at the centre (km)
in vec4 in_made;         // eye distance when made (km), layer; the previous texture's (crossfade; layer −1: none)
in float in_fade;        // weight of the new texture in the crossfade (1: no fade)
uniform vec3 imp_up;
flat out vec4 v_made;
flat out float v_fade;
flat out float v_dist;
out vec2 v_uv;
void main() {
    int corner = gl_VertexID & 3;
    vec2 sgn = vec2((corner & 1) == 0 ? -1.0 : 1.0, (corner & 2) == 0 ? -1.0 : 1.0);
    vec3 rel = in_centre_hs.xyz - cam_eye;
    float d = length(rel);
    vec3 n = rel / d;
    vec3 f1 = cross(n, imp_up);
    f1 = dot(f1, f1) > 1e-8 ? normalize(f1) : normalize(cross(n, vec3(1.0, 0.0, 0.0)));
    vec3 f2 = cross(f1, n);
    vec3 p = rel + in_centre_hs.w * (sgn.x * f1 + sgn.y * f2);
    v_made = in_made; v_fade = in_fade; v_dist = d;
    v_uv = 0.5 * (sgn + 1.0);
    gl_Position = vec4(dot(p, cam_right) / (cam_tan_half * cam_aspect), dot(p, cam_up) / cam_tan_half, 0.0,
                       dot(p, cam_forward));
}
