#version 430
#extension GL_ARB_shader_viewport_layer_array : require
// One instance per (metaball, cube face, distance shell) that the metaball's image reaches
// (fastpath.transmittance.splat_instances): a quad over the bounding box of the image of the cone of rays
// from the source that hit the metaball's sphere, in the layer (face, shell) of the layered target.
// Quads rather than point sprites: no 255 px limit and no clipping by the centre.
#ifndef SHELLS
#define SHELLS 32
#endif
in vec4 in_rel_q;        // centre − source (km), centre density q
in vec4 in_box;          // face-plane bounding box lo.xy, hi.xy
in vec4 in_shell;        // distance interval [x, y) of the shell (km), radius (z), face (w)
in float in_layer;
uniform float guard;     // the face plane spans [−guard, guard]²
flat out vec3 v_rel;
flat out float v_q;
flat out float v_radius;
flat out vec2 v_shell;
flat out int v_face;
out vec2 v_uv;
void main() {
    int corner = gl_VertexID & 3;
    vec2 uv = vec2((corner & 1) == 0 ? in_box.x : in_box.z, (corner & 2) == 0 ? in_box.y : in_box.w);
    v_rel = in_rel_q.xyz; v_q = in_rel_q.w; v_radius = in_shell.z; v_shell = in_shell.xy; v_face = int(in_shell.w);
    v_uv = uv;
    gl_Layer = int(in_layer);
    gl_Position = vec4(uv / guard, 0.0, 1.0);
}
