// ℓ(x, d): the distance from x (inside the air box [box_lo, box_hi]) along d to the box (scene.atmosphere).
uniform vec3 box_lo;
uniform vec3 box_hi;

float exit_dist(vec3 x, vec3 d) {
    float t = 1e30;
    for (int i = 0; i < 3; ++i) {
        if (d[i] > 0.0) t = min(t, (box_hi[i] - x[i]) / d[i]);
        else if (d[i] < 0.0) t = min(t, (box_lo[i] - x[i]) / d[i]);
    }
    return max(t, 0.0);
}
