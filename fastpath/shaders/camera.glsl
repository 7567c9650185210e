// The ray convention of scene.camera: pixel (x, y) with y from the top; gl_FragCoord has y from the bottom.
uniform vec3 cam_eye;
uniform vec3 cam_forward;
uniform vec3 cam_right;
uniform vec3 cam_up;
uniform float cam_tan_half;
uniform float cam_aspect;
uniform vec2 cam_size;

vec3 camera_ray(vec2 frag_coord) {
    vec2 xy = vec2(frag_coord.x, cam_size.y - frag_coord.y);
    float sx = (2.0 * xy.x / cam_size.x - 1.0) * cam_tan_half * cam_aspect;
    float sy = (1.0 - 2.0 * xy.y / cam_size.y) * cam_tan_half;
    return normalize(cam_forward + sx * cam_right + sy * cam_up);
}
