"""The paper's hardware method in moderngl (OpenGL 4.3+, headless EGL).

Not built yet: the glow lookup table (Eqs. 1–7), the strokes, the metaball
clouds with octree LOD (Eqs. 9–12) and the impostors (Eq. 13) come with their
issues. Consumes :mod:`scene`; never imports :mod:`groundtruth`.
"""
