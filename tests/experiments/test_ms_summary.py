"""ms-summary: the cloud's octave setting chosen across finished ms-study grids."""

import json

import pytest

from experiments.ms_summary import run


def _study(path, mre_by_setting, sky=False):
    rows = [{"octaves": None, "glow_ms": None, "sky_ms": False, "vs_multiple": {"mean_rel_error": 0.9}}]
    for (n, a, b, c), mre in mre_by_setting.items():
        rows.append({"octaves": {"n": n, "a": a, "b": b, "c": c}, "glow_ms": {"model": "transport"}, "sky_ms": sky,
                     "vs_multiple": {"mean_rel_error": mre}})
        if sky:  # the same setting without the sun's higher orders: not the full model, ignored
            rows.append({"octaves": {"n": n, "a": a, "b": b, "c": c}, "glow_ms": {"model": "transport"},
                         "sky_ms": False, "vs_multiple": {"mean_rel_error": 0.0}})
    # a named model on the same octaves (the cloud's diffusion): listed as a model, never a grid setting
    rows.append({"model": "diffusion", "octaves": {"n": 4, "a": 0.5, "b": 0.95, "c": 0.5},
                 "glow_ms": {"model": "transport"}, "sky_ms": sky,
                 "vs_multiple": {"mean_rel_error": 0.01, "mean_rel_error_pooled4": 0.005}})
    # an ablation, better than every model here: summarised apart, never the best model
    rows.append({"model": "diffusion-unshadowed", "ablation": True, "octaves": {"n": 4, "a": 0.5, "b": 0.95, "c": 0.5},
                 "glow_ms": {"model": "transport"}, "sky_ms": sky,
                 "vs_multiple": {"mean_rel_error": 0.001, "mean_rel_error_pooled4": 0.001}})
    path.mkdir(parents=True)
    (path / "study.json").write_text(json.dumps({"rows": rows, "reference_noise": {"multiple_mean_rel_error_floor": 0.1},
                                                 "references": {"multiple": {"key": path.name}}}))


def test_the_lowest_mean_over_the_scenes_is_chosen(tmp_path):
    A, B = (4, 0.5, 0.5, 0.5), (4, 0.5, 0.95, 0.5)
    _study(tmp_path / "one", {A: 0.10, B: 0.12})
    _study(tmp_path / "two", {A: 0.30, B: 0.20}, sky=True)
    res = run(tmp_path, ["one", "two"], tmp_path / "summary.json")
    assert res["chosen"]["octaves"] == {"n": 4, "a": 0.5, "b": 0.95, "c": 0.5}
    assert res["chosen"]["mean_over_scenes"] == pytest.approx(0.16)
    assert json.loads((tmp_path / "summary.json").read_text())["floors"] == {"one": 0.1, "two": 0.1}
    assert res["models"]["diffusion"]["mean_over_scenes"] == pytest.approx(0.01)
    assert res["models"]["diffusion"]["pooled4_mean_over_scenes"] == pytest.approx(0.005)
    assert res["models"]["single"]["mean_over_scenes"] == pytest.approx(0.9)
    assert res["best_model"] == "diffusion"
    assert res["ablations"]["diffusion-unshadowed"]["mean_over_scenes"] == pytest.approx(0.001)
    assert "diffusion-unshadowed" not in res["models"]


def test_a_missing_study_names_what_to_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="run the ms-study"):
        run(tmp_path, ["absent"], tmp_path / "summary.json")


def test_the_code_holds_what_the_committed_summary_chose():
    """CLOUD_OCTAVES and DEFAULT_MS_MODEL are the choices of results/ms-study/summary.json: regenerating the
    studies and the summary must be followed by updating them (or this fails)."""
    from pathlib import Path

    from scene.settings import CLOUD_OCTAVES, DEFAULT_MS_MODEL
    path = Path(__file__).resolve().parents[2] / "results" / "ms-study" / "summary.json"
    if not path.is_file():
        pytest.skip(f"{path} is missing: python -m experiments ms-summary makes it")
    summary = json.loads(path.read_text())
    assert summary["chosen"]["octaves"] == {"n": CLOUD_OCTAVES.n, "a": CLOUD_OCTAVES.a, "b": CLOUD_OCTAVES.b,
                                            "c": CLOUD_OCTAVES.c}
    assert summary["best_model"] == DEFAULT_MS_MODEL


@pytest.mark.parametrize("gain, kept", [(0.003, True), (0.02, False)])
def test_the_current_setting_is_kept_unless_beaten_by_more_than_the_margin(tmp_path, gain, kept):
    """A challenger better by ≤ MARGIN leaves CLOUD_OCTAVES chosen (the grid's best is recorded beside it)."""
    from experiments.ms_summary import MARGIN
    from scene.settings import CLOUD_OCTAVES
    assert 0.003 < MARGIN < 0.02
    cur, other = CLOUD_OCTAVES.key(), (8, 0.35, 0.5, 0.5)
    _study(tmp_path / "one", {cur: 0.20, other: 0.20 - gain})
    res = run(tmp_path, ["one"], tmp_path / "summary.json")
    assert res["kept_current_octaves"] is kept
    assert res["grid_best"]["octaves"] == dict(zip("nabc", other))
    assert res["chosen"]["octaves"] == dict(zip("nabc", cur if kept else other))


def test_the_current_model_is_kept_unless_beaten_by_more_than_the_margin():
    from experiments.ms_summary import MARGIN, _keep_current
    assert _keep_current("b", 0.100, "a", 0.100 + 0.6 * MARGIN) == ("a", True)
    assert _keep_current("b", 0.100, "a", 0.100 + 2.0 * MARGIN) == ("b", False)
    assert _keep_current("a", 0.100, "a", 0.100) == ("a", False)
    assert _keep_current("b", 0.100, "a", None) == ("b", False)
