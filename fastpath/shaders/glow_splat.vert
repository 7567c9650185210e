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
void main() {
    v_pos = in_pos; v_power = in_power;
#if DIRECT_SHADOW
    v_shadow = in_shadow;
#endif
}
