"""A preset rendered both ways and compared: the fast path (the paper's method) against the Mitsuba reference.

    python examples/render_and_compare.py [PRESET]      # tiny by default (its reference is stored)

Radiance is in W km⁻² sr⁻¹ at 675 / 520 / 460 nm (the channels R, G, B).
"""

import sys

import scene
from experiments.metrics import all_metrics
from experiments.presets import load_scene
from fastpath.renderer import FastRenderer
from groundtruth.reference import ReferenceSettings, reference

s = load_scene(sys.argv[1] if len(sys.argv) > 1 else "tiny")
storm = scene.build_storm(s)                       # strokes, point sources, metaball cloud, air, camera
frame = FastRenderer().render(storm)               # the paper's single scattering: glow, cloud, strokes
ref = reference(storm, ReferenceSettings(scattering="single", integrator="equiangular", spp=4096, passes=16,
                                         width=s.camera.width, height=s.camera.height))
m = all_metrics(ref.mean, frame.layers["view"], ref.variance)     # metrics take (reference, test)
print(f"{s.name}: fast path {frame.times['total'] * 1e3:.0f} ms, reference {ref.sidecar['spp']} spp; "
      f"relative MSE {m['rel_mse']:.3f}, brightness {[round(x, 3) for x in m['mean_ratio']]}")
