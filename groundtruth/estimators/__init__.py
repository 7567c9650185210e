"""The equiangular reference's estimators, one module each, over the medium and lights they share.

* :mod:`.shared`: the medium (air, cloud, ground, bounded air, sun, sky), the point lights and their
  selection, the equiangular angle tables, the tabulated free flight, the sun's, sky's and ground's next
  events, Russian roulette.
* :mod:`.path`: the camera path every estimator walks (delta tracking, phase or ground sampling).
* :mod:`.product` (``sampling = "product"``, the default): the pair (light, distance) from an equiangular
  angle table or a tabulated free flight under one-sample MIS.
* :mod:`.directed` (``"directed"``): product, with scattering directions mixed with a light-directed density.
* :mod:`.hybrid` (``"hybrid"``): directed, for the labelled paths the light tracer (:mod:`.light_tracing`)
  does not count.
* :mod:`.vpl` (``"vpl"``): the hybrid, less the air's higher orders in air clear of the cloud's occupied
  cells, which it gathers from the photons' air vertices as virtual point lights.
* :mod:`.kulla` (``"kulla"``): the first estimator (Kulla & Fajardo 2012), the benchmarks' baseline.

:func:`groundtruth.equiangular.equiangular_scene` builds a Mitsuba scene rendered by one of them. Importing
an estimator module needs a Mitsuba variant set (its integrator derives from ``mi.SamplingIntegrator``);
this package and :mod:`.shared` and :mod:`.light_tracing` do not.
"""
