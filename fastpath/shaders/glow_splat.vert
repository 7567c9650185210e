#version 430
#ifndef DIRECT_SHADOW
#define DIRECT_SHADOW 0
#endif
in vec3 in_pos;
in vec3 in_power;
out vec3 v_pos;
out vec3 v_power;
#if DIRECT_SHADOW
in float in_shadow;  // the source's layer in the shadow maps
out float v_shadow;
#endif
#ifndef EXITANT_PROFILE
#define EXITANT_PROFILE 0
#endif
#if EXITANT_PROFILE
in vec3 in_normal;  // a virtual source's outward face normal
out vec3 v_normal;
#endif
void main() {
    v_pos = in_pos; v_power = in_power;
#if EXITANT_PROFILE
    v_normal = in_normal;
#endif
#if DIRECT_SHADOW
    v_shadow = in_shadow;
#endif
}
