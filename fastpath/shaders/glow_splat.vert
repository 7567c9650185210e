#version 430
in vec3 in_pos;
in vec3 in_power;
out vec3 v_pos;
out vec3 v_power;
void main() { v_pos = in_pos; v_power = in_power; }
