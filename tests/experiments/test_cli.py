"""The command line: the scene verb, clean errors for bad input."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import scene

from ..conftest import REPO


def run(*args, cwd=REPO, env=None):
    """``python -m experiments ARGS`` in a subprocess (``env``: variables added to this process's)."""
    return subprocess.run([sys.executable, "-m", "experiments", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300, env=None if env is None else {**os.environ, **env})


def test_scene_verb_writes_summary_preview_and_resolved_config(tmp_path):
    r = run("scene", "tiny", "--out", str(tmp_path), "--set", "fastpath.epsilon=0.5", "--preview-width", "48")
    assert r.returncode == 0, r.stderr
    assert "point_sources" in r.stdout and "metaballs" in r.stdout
    assert (tmp_path / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["summary"]["point_sources"] == 10
    assert summary["provenance"]["command"].startswith("python -m experiments scene tiny")
    resolved = scene.load(tmp_path / "scene.toml")
    assert resolved.fastpath.epsilon == 0.5
    assert summary["summary"]["hash"] == scene.scene_hash(resolved)
    assert not list(tmp_path.glob("*.tmp*")), "no temporary files left behind"


def test_bad_scene_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[cloud]\nkappa = -1.0\n")
    r = run("scene", str(p))
    assert r.returncode == 2 and "cloud.kappa = -1.0" in r.stderr


def test_fastpath_render_with_cloud_flags_writes_layers_and_resolved_config(tmp_path):
    out = tmp_path / "fastpath.exr"  # --out is a directory: the files are named after the renderer
    r = run("render", "tiny", "--renderer", "fastpath", "--transmittance", "splat", "--lod", "off",
            "--epsilon", "0.5", "--width", "32", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    resolved = scene.load(out.with_suffix(".toml"))
    assert (resolved.fastpath.transmittance, resolved.fastpath.lod, resolved.fastpath.epsilon) == ("splat", False, 0.5)
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["transmittance"] == "splat" and side["lod"] is False and side["epsilon"] == 0.0
    assert side["cut_total"] == side["metaballs"] * side["point_sources"]
    for layer in ("view", "strokes", "transmittance"):
        assert out.with_name(f"fastpath.{layer}.exr").exists()


def test_compare_writes_metrics_and_panels_against_a_stored_reference(tmp_path):
    r = run("compare", "tiny", "--width", "64", "--spp-single", "4096", "--scattering", "single",
            "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "compare.json").read_text())
    m = res["modes"]["single"]
    assert m["reference"]["spp"] == 4096 and m["reference"]["integrator"] == "equiangular"
    assert 0.0 < m["ssim_tonemapped"] < 1.0
    assert set(m["metrics"]) >= {"rel_mse", "rel_mse_debiased", "rmse", "mean_rel_error", "flip_hdr", "mean_ratio"}
    assert (tmp_path / "compare.png").is_file() and (tmp_path / "scene.toml").is_file()
    # tiny's T = 1.5 km keeps about 31 % of the whole ray's glow: compare says so, and which T keeps 99 %
    assert "warning: fastpath.truncation = 1.5 km keeps" in r.stderr
    assert max(res["truncation"]["kept_fraction"]) < 0.5 and res["truncation"]["T_keeping_share_km"] > 5.0


def test_ms_study_measures_the_models_against_its_reference(tmp_path):
    """ms-study on a tiny reference it renders itself (a private cache): every model's row, the reference's
    noise floor from its halves, the frame times and the table's precompute."""
    import os
    env_cache = tmp_path / "cache"
    r = subprocess.run([sys.executable, "-m", "experiments", "ms-study", "tiny", "--set", "fastpath.truncation=6",
                        "--width", "16", "--spp-multiple", "16", "--spp-single", "16", "--ms-estimator", "equiangular.vpl",
                        "--render-reference", "--timing-width", "32", "--repeats", "1", "--out", str(tmp_path / "s")],
                       capture_output=True, text=True, cwd=REPO, timeout=300,
                       env={**os.environ, "TESTBED_CACHE": str(env_cache)})
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "s" / "study.json").read_text())
    models = [(row["octaves"] is not None, (row["glow_ms"] or {}).get("model"), row.get("model"))
              for row in res["rows"]]
    assert models == [(False, None, None), (True, None, None), (False, "transport", None), (True, "transport", None),
                      (True, "transport", "diffusion"), (False, "transport", "diffusion-cloud"),
                      (True, "transport", "diffusion-unshadowed"), (True, "transport", "diffusion-buildup"),
                      (True, "transport", "diffusion-isotropic-air-sources"),
                      (True, "transport", "diffusion-isotropic-higher-orders")]
    assert [row.get("ablation", False) for row in res["rows"]] == [False] * 6 + [True] * 4
    assert res["rows"][4]["diffusion_solve"]["unknowns"] > 0
    ablated = [{k: row["diffusion"][k] for k in ("direct_shadow", "air_buildup", "air_profile", "higher_orders")}
               for row in res["rows"][6:]]
    assert ablated == [{"direct_shadow": False, "air_buildup": False, "air_profile": "exitant",
                        "higher_orders": "diffuse-shadow"},
                       {"direct_shadow": True, "air_buildup": True, "air_profile": "exitant",
                        "higher_orders": "diffuse-shadow"},
                       {"direct_shadow": True, "air_buildup": False, "air_profile": "isotropic",
                        "higher_orders": "diffuse-shadow"},
                       {"direct_shadow": True, "air_buildup": False, "air_profile": "exitant",
                        "higher_orders": "isotropic"}]
    assert 0.0 < res["reference_noise"]["multiple_mean_rel_error_floor"] < 1.0
    # the cloud's pixels and the clear air apart: their pixel-weighted mean is the row's
    for row in res["rows"]:
        reg = row["vs_multiple_mean_rel_error_by_region"]
        n = reg["cloud_pixels"] + reg["clear_air_pixels"]
        assert reg["cloud_pixels"] > 0 and reg["clear_air_pixels"] > 0
        assert (reg["cloud"] * reg["cloud_pixels"] + reg["clear_air"] * reg["clear_air_pixels"]) / n == \
            pytest.approx(row["vs_multiple"]["mean_rel_error"], rel=1e-9)
    fl = res["reference_noise"]["multiple_mean_rel_error_floor_by_region"]
    assert 0.0 < fl["cloud"] < 2.0 and 0.0 < fl["clear_air"] < 2.0
    assert res["timing"]["transport_table_precompute_s"] > 0 and res["timing"]["ratio_transport_over_single"] > 0
    assert res["timing"]["diffusion_solve_s"] > 0 and res["timing"]["ratio_diffusion_over_single"] > 0
    assert res["truncation_km"] == 6.0 and (tmp_path / "s" / "scene.toml").is_file()
    ms = res["references"]["multiple"]
    assert (ms["integrator"], ms["sampling"]) == ("equiangular", "vpl")
    # the default model's time to its error against the reference's time to the same error by its noise alone
    tte, floor = res["time_to_error"], res["reference_noise"]["multiple_mean_rel_error_floor"]
    assert tte["model"] == "diffusion" and tte["mean_rel_error"] == res["rows"][4]["vs_multiple"]["mean_rel_error"]
    assert tte["reference_seconds"] > 0 and tte["fast_path_first_frame_s"] == res["timing"]["diffusion_first_frame_s"]
    assert tte["reference_seconds_to_error"] == pytest.approx(
        tte["reference_seconds"] * (floor / tte["mean_rel_error"]) ** 2, rel=1e-12)


def test_animate_renders_the_camera_path_and_resumes(tmp_path):
    keys = "[{position=[0.0,-8.0,0.8],look_at=[0.0,0.0,2.4]},{position=[6.0,-5.0,0.8],look_at=[0.0,0.0,2.4]}]"
    args = ("animate", "tiny", "--set", f"animation.keyframes={keys}", "--frames", "3", "--width", "32",
            "--out", str(tmp_path))
    r = run(*args)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "frames.json").read_text())
    assert res["n_frames"] == 3 and [f["frame"] for f in res["frames"]] == [0, 1, 2]
    assert (tmp_path / "frame-0002.png").read_bytes()[:4] == b"\x89PNG"
    stamp = (tmp_path / "frame-0001.exr").stat().st_mtime_ns
    again = run(*args)
    assert again.returncode == 0 and "frame 2/3" not in again.stderr  # nothing left to render
    assert (tmp_path / "frame-0001.exr").stat().st_mtime_ns == stamp
    # frames are tasks: two workers write the files one writes
    two = tmp_path / "two-workers"
    r = run(*args[:-1], str(two), "--executor", "local", "--workers", "2")
    assert r.returncode == 0, r.stderr
    from scene.exr import read_exr
    for i in range(3):
        assert np.array_equal(read_exr(two / f"frame-{i:04d}.exr")[0], read_exr(tmp_path / f"frame-{i:04d}.exr")[0])
    assert json.loads((two / "frames.json").read_text())["executor"]["workers"] == 2
    # the same path drawn with the hierarchical impostors
    imp = tmp_path / "impostors"
    r = run(*args[:-1], str(imp), "--c-dist", "0.2", "--c-ang", "5")
    assert r.returncode == 0, r.stderr
    res = json.loads((imp / "frames.json").read_text())
    assert res["impostors"]["c_dist"] == 0.2 and res["frames"][0]["impostors"]["impostors"] > 0


def test_animate_flight_with_flashes_writes_frames_and_a_gif(tmp_path):
    """Fig. 7's flight (shortened): frames follow the flash schedule; a frame without a lit flash shows the
    night sky's light alone, dimmer than the flashes' frames; one exposure for the run, from the flashes."""
    from scene.flashes import schedule
    args = ("animate", "fig7", "--frames", "6", "--width", "24", "--set", "flashes.count=3",
            "--set", "flashes.fps=4", "--set", "cloud.resolution=[16,16,8]", "--out", str(tmp_path))
    r = run(*args)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "frames.json").read_text())
    assert len(res["flashes"]) == 3 and all(0 < f["duration_s"] < 0.5 for f in res["flashes"])
    assert (tmp_path / "animation.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    s = scene.with_overrides(scene.load(tmp_path / "scene.toml"), {})
    flashes = schedule(s)
    from scene.exr import read_exr
    for f in res["frames"]:
        lit = [k for k, fl in enumerate(flashes) if fl.lit(f["frame"] / 4.0)]
        assert f["flashes_lit"] == lit
        img = read_exr(tmp_path / f["exr"])[0]
        assert img.max() > 0
        assert f["p99_luminance"] == pytest.approx(float(np.percentile(img.mean(axis=-1), 99)), rel=1e-5)
    p_lit = [f["p99_luminance"] for f in res["frames"] if f["flashes_lit"]]
    p_dark = [f["p99_luminance"] for f in res["frames"] if not f["flashes_lit"]]
    assert p_lit and p_dark and max(p_dark) < min(p_lit)
    assert [f["exposure"] for f in res["frames"]] == pytest.approx([1.0 / float(np.median(p_lit))] * len(p_lit + p_dark))


def test_animate_without_a_path_is_a_user_error():
    r = run("animate", "tiny", "--frames", "2")
    assert r.returncode == 2 and "no camera path" in r.stderr and "Traceback" not in r.stderr


def test_impostors_sweep_measures_time_error_and_popping_and_resumes(tmp_path):
    keys = "[{position=[0.0,-8.0,0.8],look_at=[0.0,0.0,2.4]},{position=[6.0,-5.0,0.8],look_at=[0.0,0.0,2.4]}]"
    args = ("impostors", "tiny", "--set", f"animation.keyframes={keys}", "--frames", "4", "--width", "32",
            "--set", "fastpath.impostors.c_dist=0.2", "--c-ang", "0", "90", "--crossfade", "0", "2", "--out", str(tmp_path))
    r = run(*args)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "impostors.json").read_text())
    assert {p["c_dist"] for p in res["points"]} == {0.2}  # --c-dist is an alias of the scene's fastpath.impostors.c_dist
    pts = {(p["c_ang"], p["crossfade_frames"]): p for p in res["points"]}
    assert len(pts) == 4 and (tmp_path / "impostors.png").is_file()
    # C_ang 0 re-renders every texture every frame; C_ang 90 makes them once on this path
    assert all(n == m for n, m in zip(pts[0.0, 0]["per_frame"]["rendered"], pts[0.0, 0]["per_frame"]["impostors"]))
    assert sum(pts[90.0, 0]["per_frame"]["rendered"][1:]) < sum(pts[0.0, 0]["per_frame"]["rendered"][1:])
    for p in res["points"]:
        assert len(p["per_frame"]["popping"]) == 4 and p["time_with_s"] > 0 and p["speedup"] > 0
    # textures kept for the whole path are staler than textures made every frame
    assert pts[90.0, 0]["cloud_rel_mse_mean"] > pts[0.0, 0]["cloud_rel_mse_mean"]
    again = run(*args)
    assert again.returncode == 0 and "C_dist 0.2, C_ang" not in again.stderr  # every point was kept


def test_sweep_writes_points_and_resumes(tmp_path):
    args = ("sweep", "tiny", "--param", "truncation", "--values", "1.5", "15", "--width", "64", "--ref-spp", "4096",
            "--out", str(tmp_path))
    r = run(*args)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "sweep.json").read_text())
    assert [p["value"] for p in res["points"]] == [1.5, 15.0] and res["paper_value"] == 1.5
    # the untruncated glow is far closer to the reference away from the channel
    assert res["points"][1]["rel_mse_away"] < 0.1 * res["points"][0]["rel_mse_away"]
    assert (tmp_path / "sweep.png").is_file()
    again = run(*args)
    assert again.returncode == 0 and "truncation = " not in again.stderr  # both points were kept


def test_pareto_front_keeps_the_undominated_points():
    from experiments.sweep import pareto
    assert pareto([1.0, 2.0, 3.0, 0.5], [0.5, 0.2, 0.3, 0.9]) == [3, 0, 1]


def test_figures_records_missing_references_and_unreproduced_panels(tmp_path):
    # a cache of its own, and a size no reference is stored at (tests/references holds fig5 at 45×30, the
    # references of ms-summary's fig5 study)
    cache = {"TESTBED_CACHE": str(tmp_path / "cache")}
    r = run("figures", "fig5", "--width", "21", "--timing-width", "48", "--repeats", "1", "--out", str(tmp_path),
            env=cache)
    assert r.returncode == 0, r.stderr
    f5 = json.loads((tmp_path / "fig5" / "figure.json").read_text())
    row = f5["rows"][0]
    assert row["scene"] == "fig5" and row["resolution"] == [21, 14]
    for mode in ("single", "multiple"):  # not cached at 21×14: the row says how to make it
        ref = row["references"][mode]
        assert ref["missing"] and "experiments render fig5 --renderer groundtruth" in ref["command"]
    t = f5["timing"]
    assert t["resolution"] == [48, 32] and t["speedup"] > 1  # the octree LOD is faster than every leaf
    assert {q["quantity"] for q in f5["table"]} >= {"frame with octree, s", "frame without octree, s", "speed-up"}
    assert (tmp_path / "fig5" / "figure.png").is_file()
    assert (tmp_path / "fig5" / "figure.pdf").read_bytes()[:5] == b"%PDF-"  # the vector copy beside the PNG
    assert (tmp_path / "fig5" / "images" / "fig5.fastpath_no_lod.exr").is_file()
    again = run("figures", "fig5", "--width", "21", "--timing-width", "48", "--out", str(tmp_path), env=cache)
    assert again.returncode == 0 and "done in" not in again.stderr  # rows kept


@pytest.mark.slow
def test_figure_7_has_its_terrain_still_and_its_flight(tmp_path):
    r = run("figures", "fig7", "--width", "21", "--repeats", "1", "--flight-width", "16", "--out", str(tmp_path),
            env={"TESTBED_CACHE": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stderr
    f7 = json.loads((tmp_path / "fig7" / "figure.json").read_text())
    assert f7["rows"][0]["scene"] == "fig7" and not f7["not_reproduced"]  # the terrain still beside Mitsuba
    fl = f7["flight"]  # and the flight simulation with its flashes
    assert fl["frames"] == 40 and fl["flashes"] == 12 and 0 < fl["frames_with_light"] < 40
    assert (tmp_path / "fig7" / "flight" / "animation.gif").is_file()
    assert (tmp_path / "fig7" / "flight" / "animation.mp4").is_file()


def test_report_shows_every_result_and_links_its_files(tmp_path):
    """The report over a results tree holding the committed Fig. 6 and tiny comparison (the figures verb that
    makes them is tested above)."""
    results = tmp_path / "results"
    shutil.copytree(REPO / "results" / "figures" / "fig6", results / "figures" / "fig6")
    shutil.copytree(REPO / "results" / "compare" / "tiny", results / "compare" / "tiny")
    r = run("report", "--results", str(results))
    assert r.returncode == 0, r.stderr
    page = (results / "index.html").read_text()
    assert "report: " + str(results / "index.html") in r.stdout
    for section in ("figures", "compare", "impostors", "sweep", "bench"):
        assert f'id="{section}"' in page
    assert 'src="compare/tiny/compare.png"' in page and "fig6f" in page
    f6 = json.loads((results / "figures" / "fig6" / "figure.json").read_text())
    assert [row["scene"] for row in f6["rows"]] == ["fig6a", "fig6b", "fig6c", "fig6d", "fig6e", "fig6f"]
    assert not f6["not_reproduced"]  # the sunset (e, f) is reproduced
    assert "nothing here yet" in page  # the sections without results say so


def test_equal_error_extrapolates_each_integrator_from_its_probe(tmp_path):
    r = run("bench", "tiny", "--equal-error", "--width", "32", "--ref-spp", "256", "--probe-spp", "16", "16", "16",
            "16", "--probe-passes", "4", "--scattering", "single", "--render-reference", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "equal-error.json").read_text())
    rows = res["modes"]["single"]
    for integ in ("equiangular", "equiangular-kulla", "volpath"):
        row = rows[integ]
        assert row["c"] > 0 and row["s_per_spp"] > 0
        # the model: 1 % RMSE needs c / 1e-4 spp; the fast path's error, c / e_fast
        assert row["time_to_1pct_rmse_s"] == pytest.approx(row["c"] / 1e-4 * row["s_per_spp"])
        assert row["time_to_fastpath_error_s"] == pytest.approx(row["c"] / res["fastpath"]["rel_mse_vs_single"]
                                                                * row["s_per_spp"])
    # equiangular sampling is the lower-variance estimator, and the product sampler lower than the first one
    assert rows["equiangular"]["c"] < rows["equiangular-kulla"]["c"] < rows["volpath"]["c"]
    assert rows["equiangular"]["reference"]["sampling"] == "product"
    assert rows["equiangular-kulla"]["reference"]["sampling"] == "kulla"
    assert "infinite variance" in res["caveat"]


def test_the_default_jobs_steps_parse():
    """The README's main job runs these verbs; each must parse with every option its command reads."""
    from experiments.cli import build_parser, default_steps
    for argv in default_steps():
        args = build_parser().parse_args(argv)
        assert callable(args.func)
        if argv[0] in ("render", "figures"):
            assert args.executor == "local" and args.workers is None
        if argv[0] == "render":
            assert getattr(args, "multiple_scattering", None) is None  # the scene's: single scattering


@pytest.mark.slow
def test_ms_study_without_a_cloud_has_no_diffusion_solve(tmp_path):
    """Without a cloud the diffusion models are the transport model: same frame, no solve (it crashed once on
    the missing solve record)."""
    import os
    r = subprocess.run([sys.executable, "-m", "experiments", "ms-study", "tiny", "--set", "cloud.generator=none",
                        "--set", "fastpath.truncation=6", "--width", "16", "--spp-multiple", "16", "--spp-single", "16",
                        "--integrator", "equiangular", "--render-reference", "--timing-width", "32", "--repeats", "1",
                        "--out", str(tmp_path / "s")],
                       capture_output=True, text=True, cwd=REPO, timeout=300,
                       env={**os.environ, "TESTBED_CACHE": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "s" / "study.json").read_text())
    rows = {row.get("model") or (row["octaves"] is not None, (row["glow_ms"] or {}).get("model")): row
            for row in res["rows"]}
    transport = rows[(True, "transport")]["vs_multiple"]["mean_rel_error"]
    assert rows["diffusion"]["vs_multiple"]["mean_rel_error"] == pytest.approx(transport, rel=1e-12)
    assert rows["diffusion"]["diffusion_solve"] is None and res["timing"]["diffusion_solve_s"] == 0.0
    reg = rows["diffusion"]["vs_multiple_mean_rel_error_by_region"]
    assert reg["cloud_pixels"] == 0 and reg["cloud"] is None and reg["clear_air"] == pytest.approx(transport)


def test_export_mitsuba_writes_stock_xml_and_the_resolved_scene(tmp_path):
    from experiments.cli import main
    from groundtruth.mitsuba_xml import STOCK_PLUGINS, plugin_types
    assert main(["export-mitsuba", "tiny", "--out", str(tmp_path), "--width", "16", "--scattering", "single"]) == 0
    assert plugin_types(tmp_path / "scene.xml") <= set(STOCK_PLUGINS)
    assert (tmp_path / "sigma_t.vol").read_bytes()[:3] == b"VOL"
    assert scene.load(tmp_path / "scene.toml") == scene.load(REPO / "experiments" / "scenes" / "tiny.toml")


def test_flags_that_alias_settings_land_in_the_resolved_scene(tmp_path):
    """A flag that names a setting sets that field of the TOML written beside the result, and a former
    spelling still runs (the commands results recorded)."""
    from experiments.cli import build_parser, resolve
    args = build_parser().parse_args(["render", "tiny", "--renderer", "groundtruth", "--spp", "32", "--passes", "8",
                                      "--integrator", "equiangular", "--multiple-scattering", "diffusion",
                                      "--epsilon", "0.05"])
    s = resolve(args)
    assert (s.reference.spp, s.reference.passes, s.reference.integrator) == (32, 8, "equiangular")
    assert s.fastpath.epsilon == 0.05 and s.fastpath.multiple_scattering.cloud_lights_air
    old = build_parser().parse_args(["sweep", "tiny", "--param", "epsilon", "--values", "0.1", "--ref-spp", "64",
                                     "--ref-passes", "4"])
    assert (old.spp_single, old.passes) == (64, 4)
    sweep_help = build_parser()._subparsers._group_actions[0].choices["sweep"].format_help()
    assert "--spp-single" in sweep_help and "--ref-spp" not in sweep_help  # one spelling listed


def test_a_result_whose_scene_changed_is_flagged_stale(tmp_path):
    """staleness re-resolves a result's command (its --set overrides and aliased flags included) and compares
    the scene hash it records with today's."""
    from experiments.staleness import stale_results
    current = scene.scene_hash(scene.with_overrides(scene.load(REPO / "experiments" / "scenes" / "tiny.toml"),
                                                    {"fastpath.epsilon": 0.5}))
    for name, recorded in (("fresh", current), ("old", "0000000000000000")):
        d = tmp_path / name
        d.mkdir()
        (d / "r.json").write_text(json.dumps({"scene": "tiny", "scene_hash": recorded, "provenance": {
            "command": "python -m experiments render tiny --renderer fastpath --epsilon 0.5"}}))
    (tmp_path / "nohash.json").write_text(json.dumps({"command": "python -m experiments report"}))
    # a frame of an animation (compare --frame) hashes as that frame's still
    from scene.flashes import still_scene
    still = scene.scene_hash(still_scene(scene.load(REPO / "experiments" / "scenes" / "fig7.toml"), 34))
    (tmp_path / "frame.json").write_text(json.dumps({"scene": "fig7-frame0034", "scene_hash": still,
                                                    "command": "python -m experiments compare fig7 --frame 34"}))
    # a study that records only the physical hash (ms-study) is judged by it
    tiny = scene.load(REPO / "experiments" / "scenes" / "tiny.toml")
    for name, recorded in (("study-fresh", scene.physical_hash(tiny)), ("study-old", "0000000000000000")):
        (tmp_path / f"{name}.json").write_text(json.dumps({"physical_hash": recorded, "command":
                                                           "python -m experiments ms-study tiny --width 8"}))
    stale = stale_results(tmp_path)
    assert [r["path"] for r in stale] == ["old/r.json", "study-old.json"] and stale[0]["current"] == current
    assert stale[1]["current"] == scene.physical_hash(tiny)


@pytest.mark.parametrize("argv, out", [
    (["furnace", "tiny", "--integrator", "product", "--width", "8", "--spp", "2", "--passes", "2"], "furnace.json"),
    (["infinite-medium", "tiny", "--albedo", "0.5", "--distance", "1", "--estimator", "product", "--face", "4",
      "--spp", "2", "--passes", "2"], "infinite-medium.json"),
    (["convergence", "tiny", "--estimator", "product", "--width", "8", "--spp", "1", "--passes", "2"],
     "convergence.json")])
def test_reference_check_verbs_write_their_result_and_scene(mitsuba_variant, tmp_path, argv, out):
    from experiments.cli import main
    from experiments.staleness import scene_hashes_of_command
    assert main(argv + ["--variant", mitsuba_variant, "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / out).read_text())
    assert res["rows"] and (tmp_path / "scene.toml").is_file()
    cmd = "python -m experiments " + " ".join(argv)
    assert res["scene_hash"] in scene_hashes_of_command(cmd)  # the scene given, which the staleness check replays


def test_animate_keeps_the_aspect_and_writes_an_mp4(tmp_path):
    """--width alone keeps the camera's aspect (it once gave 33×480 frames); the MP4 beside the GIF holds
    every frame (yuv420p pads the odd width)."""
    import imageio_ffmpeg
    from PIL import Image

    from experiments.cli import main
    assert main(["animate", "fig7", "--width", "33", "--frames", "3", "--out", str(tmp_path)]) == 0
    assert Image.open(tmp_path / "frame-0000.png").size == (33, 22)
    assert imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "animation.mp4"))[0] == 3
    assert json.loads((tmp_path / "frames.json").read_text())["mp4"] == "animation.mp4"


def test_refine_reference_merges_runs_and_records_their_command(mitsuba_variant, tmp_path, monkeypatch):
    """Two runs of ``refine-reference`` add their passes to one merged reference, whose sidecar names the
    command that refines it and the scene hash that command resolves (so the staleness check can replay it)."""
    from experiments.cli import main
    from experiments.staleness import scene_hashes_of_command
    argv = ["refine-reference", "tiny", "--width", "8", "--scattering", "single", "--integrator", "equiangular",
            "--passes-per-run", "2", "--spp-per-pass", "1", "--variant", mitsuba_variant, "--into", str(tmp_path)]
    monkeypatch.setattr(sys, "argv", ["experiments", *argv])
    assert main(argv) == 0 and main(argv) == 0
    (folder,) = tmp_path.iterdir()
    side = json.loads((folder / "sidecar.json").read_text())
    assert side["spp"] == 4 and side["passes"] == 4 and len(side["runs"]) == 2
    cmd = "python -m experiments " + " ".join(argv)
    assert side["command"] == cmd and all(r["command"] == cmd for r in side["runs"])
    assert side["scene_hash"] in scene_hashes_of_command(cmd)
    assert (folder / "scene.toml").is_file()


def test_a_rewritten_result_does_not_make_the_commit_dirty(tmp_path, monkeypatch):
    """provenance.git_commit: '+dirty' means the code changed; a verb rewriting tracked results (or the
    stored references) is not a change to the code that made them."""
    from experiments import provenance
    git = ["git", "-c", "user.email=t@t", "-c", "user.name=t", "-c", "commit.gpgsign=false"]
    (tmp_path / "results").mkdir()
    (tmp_path / "tests" / "references").mkdir(parents=True)
    for f in ("code.py", "results/r.json", "tests/references/x.json"):
        (tmp_path / f).write_text("0")
    for cmd in (["init", "-q"], ["add", "-A"], ["commit", "-qm", "c"]):
        subprocess.run(git + cmd, cwd=tmp_path, check=True)
    monkeypatch.setattr(provenance, "REPO", tmp_path)
    head = provenance.git_commit()
    assert len(head) == 40
    (tmp_path / "results" / "r.json").write_text("1")
    (tmp_path / "tests" / "references" / "x.json").write_text("1")
    assert provenance.git_commit() == head
    (tmp_path / "code.py").write_text("1")
    assert provenance.git_commit() == head + "+dirty"


@pytest.mark.parametrize("argv, estimator", [
    ([], "equiangular.vpl"), (["--ms-estimator", "equiangular.hybrid"], "equiangular.hybrid"),
    (["--integrator", "volpath"], "volpath"), (["--integrator", "equiangular"], "equiangular.product"),
    (["--sampling", "hybrid"], "equiangular.hybrid"),
    (["--integrator", "equiangular", "--sampling", "vpl"], "equiangular.vpl")])
def test_ms_study_reads_its_estimator_from_the_scene_and_its_former_flags(argv, estimator):
    """ms-study's reference estimator is ``reference.ms_estimator`` (``--ms-estimator``); the former
    ``--integrator`` / ``--sampling`` that recorded commands spell still give the estimator they recorded."""
    from experiments.cli import build_parser
    from experiments.verbs.ms_study import resolve_study
    args = build_parser().parse_args(["ms-study", "tiny", *argv])
    assert resolve_study(args).reference.ms_estimator == estimator
