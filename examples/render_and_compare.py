"""A preset rendered both ways and compared: the fast path (the paper's method) against the Mitsuba reference.

    python examples/render_and_compare.py [PRESET]      # tiny by default (its reference is stored)

Radiance is in W km⁻² sr⁻¹ at 675 / 520 / 460 nm (the channels R, G, B).
"""

import sys
from dataclasses import replace
from pathlib import Path

import fastpath
import groundtruth
import scene
from experiments.metrics import all_metrics
from experiments.presets import load_scene

s = load_scene(sys.argv[1] if len(sys.argv) > 1 else "tiny")
storm = scene.build_storm(s)                       # strokes, point sources, metaball cloud, air, camera
frame = fastpath.render(storm)                     # the paper's single scattering: glow, cloud, strokes
settings = replace(s.reference, scattering="single", integrator="equiangular", spp=4096, passes=16)
ref = groundtruth.render_reference(storm, groundtruth.ReferenceSettings.of(settings, s.camera.width, s.camera.height),
                                   stored=Path(__file__).parent.parent / "tests" / "references")
m = all_metrics(ref.mean, frame.layers["view"], ref.variance)     # metrics take (reference, test)
print(f"{s.name}: fast path {frame.times['total'] * 1e3:.0f} ms, reference {ref.sidecar['spp']} spp; "
      f"relative MSE {m['rel_mse']:.3f}, brightness {[round(x, 3) for x in m['mean_ratio']]}")
