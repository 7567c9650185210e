"""GL context, GL helpers and the shader library (programs compiled from ``fastpath/shaders/``, cached)."""
