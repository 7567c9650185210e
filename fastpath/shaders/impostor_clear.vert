#version 430
#extension GL_ARB_shader_viewport_layer_array : require
// Clears the layers of the impostors re-rendered this frame (a framebuffer clear would clear every layer).
in float in_layer;
void main() {
    int corner = gl_VertexID & 3;
    gl_Layer = int(in_layer);
    gl_Position = vec4((corner & 1) == 0 ? -1.0 : 1.0, (corner & 2) == 0 ? -1.0 : 1.0, 0.0, 1.0);
}
