#version 430
in vec3 in_pos;
in vec3 in_intensity;
in float in_width;
out vec3 v_pos;
out vec3 v_intensity;
out float v_width;
void main() {
    v_pos = in_pos;
    v_intensity = in_intensity;
    v_width = in_width;
}
