#version 430
// A coarse pass brought to the frame's resolution and added to it (fastpath.glow.render_glow_frame): the
// bilinear interpolation of fastpath.glow.upsample (its NumPy oracle) at each fine pixel's centre, edges
// clamped, with texelFetch so the weights are exact float32 rather than the filter's fixed point.
uniform sampler2D coarse;   // RGBA32F, GL rows (row 0 at the bottom)
uniform int scale;          // s: the coarse pass is ⌈W/s⌉ × ⌈H/s⌉
uniform ivec2 fine_size;    // (W, H)
out vec4 frag;

void axis(float fine, int n, out int i0, out int i1, out float a) {
    float x = clamp((fine + 0.5) / float(scale) - 0.5, 0.0, float(n) - 1.0);
    i0 = min(int(floor(x)), max(n - 2, 0));
    i1 = min(i0 + 1, n - 1);
    a = x - float(i0);
}

void main() {
    ivec2 n = textureSize(coarse, 0);
    int x0, x1, y0, y1;
    float ax, ay;
    axis(floor(gl_FragCoord.x), n.x, x0, x1, ax);
    // upsample's rows count from the top in both images
    axis(float(fine_size.y - 1) - floor(gl_FragCoord.y), n.y, y0, y1, ay);
    y0 = n.y - 1 - y0;
    y1 = n.y - 1 - y1;
    vec3 r0 = texelFetch(coarse, ivec2(x0, y0), 0).rgb * (1.0 - ay) + texelFetch(coarse, ivec2(x0, y1), 0).rgb * ay;
    vec3 r1 = texelFetch(coarse, ivec2(x1, y0), 0).rgb * (1.0 - ay) + texelFetch(coarse, ivec2(x1, y1), 0).rgb * ay;
    frag = vec4(r0 * (1.0 - ax) + r1 * ax, 0.0);
}
