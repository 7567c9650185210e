#version 430
// A metaball's billboard: its cumulative density along this pixel's ray (the billboard texture) gives the
// attenuation ratio α = exp(−κ q ∫f dl) of what lies behind; it adds its scattered light S (1 − α)
// attenuated by the air between it and the eye (at its centre's distance). Blending dst = src + α dst,
// back to front.
#include "camera.glsl"
#include "chord.glsl"
uniform float kappa;
flat in vec3 v_rel;
flat in float v_q;
flat in float v_radius;
flat in vec3 v_source;
#ifndef NEAR_EYE
#define NEAR_EYE 0
#endif
#ifndef POINT_SPRITE
#define POINT_SPRITE 0
#endif
#if POINT_SPRITE
flat in float v_sprite;   // impostor_build.vert: the plane half-width the sprite spans
#else
in vec2 v_plane;
#endif
out vec4 frag;
layout(location = 1) out vec4 depth;   // d (1 − α), α: composited like the colour, gives Σ d_j (T_before − T_after)
void main() {
    float beta, chord;
#if NEAR_EYE == 0
        // the ray through the plane point p (|p| = ρ) passes at b = ρ d / √(d² + ρ²) from the centre
#if POINT_SPRITE
        vec2 plane = v_sprite * (2.0 * gl_PointCoord - 1.0);   // only |plane| matters: no orientation
#else
        vec2 plane = v_plane;
#endif
        float rho2 = dot(plane, plane), d2 = dot(v_rel, v_rel);
        beta = sqrt(rho2 * d2 / (d2 + rho2)) / v_radius;
        if (beta >= 1.0) discard;
        chord = chord_full(beta);
#else
        vec3 d = camera_ray(gl_FragCoord.xy);
        float t = dot(v_rel, d);
        beta = sqrt(max(dot(v_rel, v_rel) - t * t, 0.0)) / v_radius;
        if (beta >= 1.0) discard;
        chord = chord_part(beta, -t / v_radius, 1.0);   // the chord ahead of the eye
#endif
    float alpha = exp(-kappa * v_q * v_radius * chord);
    frag = vec4(v_source * (1.0 - alpha), alpha);
    depth = vec4(sqrt(dot(v_rel, v_rel)) * (1.0 - alpha), 0.0, 0.0, alpha);
}
