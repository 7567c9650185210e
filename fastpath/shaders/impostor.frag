#version 430
// The impostor's texel: premultiplied light and transmittance T of its metaballs as seen when the texture
// was made, moved to the current eye distance: the air between the node and the eye is applied for the
// change of distance, and the depth moment Σ d_j (T_before − T_after) is shifted by it. With a previous
// texture (a crossfade after a re-render) the two are mixed by the fade weight.
// CROSSFADE 0 compiles the fade out (llvmpipe would pay for both sides of the branch).
#ifndef CROSSFADE
#define CROSSFADE 0
#endif
uniform sampler2DArray imp_colour;
uniform sampler2DArray imp_depth;
uniform vec3 sigma_air;
flat in vec4 v_made;
flat in float v_fade;
flat in float v_dist;
in vec2 v_uv;
out vec4 frag;
layout(location = 1) out vec4 depth;
void main() {
    float shift = v_dist - v_made.x;
    vec4 c = texture(imp_colour, vec3(v_uv, v_made.y));
    c.rgb *= exp(-sigma_air * shift);
    float m = texture(imp_depth, vec3(v_uv, v_made.y)).x + (1.0 - c.a) * shift;
#if CROSSFADE
    if (v_made.w >= 0.0) {
        float shift_old = v_dist - v_made.z;
        vec4 o = texture(imp_colour, vec3(v_uv, v_made.w));
        o.rgb *= exp(-sigma_air * shift_old);
        float mo = texture(imp_depth, vec3(v_uv, v_made.w)).x + (1.0 - o.a) * shift_old;
        c = mix(o, c, v_fade);
        m = mix(mo, m, v_fade);
    }
#endif
    frag = c;
    depth = vec4(m, 0.0, 0.0, c.a);
}
