#version 430
// Nothing in front: no light, transmittance 1, no depth moment.
out vec4 frag;
layout(location = 1) out vec4 depth;
void main() {
    frag = vec4(0.0, 0.0, 0.0, 1.0);
    depth = vec4(0.0, 0.0, 0.0, 1.0);
}
