"""The plain NumPy oracles of the fast path's GL passes: what each pass computes, written for clarity, not
speed. The tests compare every pass with its oracle; the renderers never import them."""
