#version 430
// One source's glow over its footprint quad, blended additively (float32 target).
#include "camera.glsl"
#include "glow_common.glsl"
flat in vec3 g_rel;
flat in vec3 g_power;
out vec4 frag;
void main() {
    frag = vec4(glow_term(camera_ray(gl_FragCoord.xy), g_rel, g_power), 0.0);
}
