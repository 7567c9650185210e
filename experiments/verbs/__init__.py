"""The command line's verbs, one module each: ``add_options(sp)`` adds its options, ``run(args)`` runs it."""

from __future__ import annotations

from . import (animate, bench, cloud_study, compare, convergence, default_job, executor_bench, export_mitsuba,
               figures, furnace, glow_study, impostors, infinite_medium, list_presets, ms_study, ms_summary, noise,
               refine_reference, render, report, show_scene, store_references, sweep, viewer_check)


VERBS = (
    ('scene', "print a scene's summary and write a preview of its strokes and cloud", show_scene),
    ('render', 'render a scene with one renderer', render),
    ('noise', 'relative RMSE and time of the Mitsuba reference against spp', noise),
    ('bench', "time the fast path's stages (medians) and write JSON", bench),
    ('glow-study', 'glow table accuracy vs size/spacing and what the truncation T keeps', glow_study),
    ('cloud-study', "the fast path's clouds (kernels, LOD, diagnostics) against the reference", cloud_study),
    ('compare', 'the fast path against the Mitsuba reference (single and multiple scattering)', compare),
    ('executor-bench', "speed-up of a reference render and an ε sweep with 1 vs N local Ray workers (pip install '.[ray]')", executor_bench),
    ('ms-study', "the fast path's multiple-scattering models (octaves, transport, diffusion) against the multiple-scattering reference", ms_study),
    ('ms-summary', "the cloud's octave setting with the lowest mean relative error over finished ms-study grids (results/ms-study/summary.json)", ms_summary),
    ('animate', "fast-path frames along the scene's camera path ([animation] key frames)", animate),
    ('impostors', 'the camera path with and without hierarchical impostors (§4.3): time, error, popping, over C_dist × C_ang × crossfade', impostors),
    ('sweep', 'fast-path error and time over one render parameter, against one reference', sweep),
    ('refine-reference', 'add passes to a merged reference kept with the results, resumable on any machine (groundtruth.refinement)', refine_reference),
    ('store-references', 'render (or take from the cache) the references of the error-regression tests into tests/references', store_references),
    ('figures', "the paper's figures (Fig. 5, 6, 7, the §4.3 fly-through) beside Mitsuba", figures),
    ('infinite-medium', "the multiple-scattering references against the exact fluence around a point source in grey air (Case & Zweifel)", infinite_medium),
    ('convergence', "the multiple-scattering estimators' time to a per-pixel error on one scene, from their passes in one run", convergence),
    ('furnace', 'the white furnace: every reference estimator in a closed conservative scene under a uniform sky', furnace),
    ('export-mitsuba', 'the scene as Mitsuba 3 XML with stock plugins and .vol grids (docs/mitsuba-export.md)', export_mitsuba),
    ('viewer-check', "open every figure row's HDR comparison page in headless Chromium and work its controls", viewer_check),
    ('report', 'one static HTML page over results/ (results/index.html)', report),
    ('default', "the default experiment (the README's main job)", default_job),
    ('list', 'list the preset scenes', list_presets),
)
"""(name, help, module) of every verb, in the order ``--help`` lists them."""
