#version 430
// The coarse pass of the shadowed glow (fastpath.source_shadow): V̄ of one source at each coarse pixel of
// its footprint, into the source's layer (set by glow_splat.geom with LAYERED).
#include "camera.glsl"
#include "glow_common.glsl"
#include "source_shadow.glsl"
flat in vec3 g_rel;
flat in float g_shadow;
out vec4 frag;
void main() {
    frag = vec4(mean_shadow(camera_ray(gl_FragCoord.xy), g_rel, g_shadow), 0.0, 0.0, 1.0);
}
