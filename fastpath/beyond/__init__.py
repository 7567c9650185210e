"""Measured extensions beyond the paper: the whole-ray glow, the multiple-scattering approximations
(octaves, the air's transport, the cloud's diffusion), the source shadow, the sun, the sky and the ground."""
