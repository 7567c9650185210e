"""The paper's method: the glow table and its splat (Eqs. 5-7), the strokes, the metaball cloud's
transmittance (Eq. 10), light (Eq. 9), octree and level of detail (Eqs. 11-12), billboards and the
hierarchical impostors (Eq. 13)."""
