"""Bad input on the command line: one line naming the flag or field and its range, exit 2, nothing written.

Table-driven and in-process (:func:`experiments.cli.main`). Every typed flag of every verb is probed at and
past its bounds, with a word and a fraction, from the parser itself; the hand-written cases below are the
inputs that once ended in tracebacks or silently wrong images.
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from experiments import cli

BASE = {  # the smallest valid command line of each verb that takes typed flags
    "scene": ["scene", "tiny"], "render": ["render", "tiny", "--renderer", "groundtruth"],
    "noise": ["noise", "tiny"], "bench": ["bench", "tiny"], "glow-study": ["glow-study", "tiny"],
    "cloud-study": ["cloud-study", "tiny"], "compare": ["compare", "tiny"],
    "executor-bench": ["executor-bench", "tiny"], "ms-study": ["ms-study", "tiny"],
    "animate": ["animate", "tiny"], "impostors": ["impostors", "tiny"],
    "sweep": ["sweep", "tiny", "--param", "epsilon", "--values", "0.2"], "figures": ["figures", "fig5"],
    "export-mitsuba": ["export-mitsuba", "tiny"], "furnace": ["furnace", "tiny"],
    "infinite-medium": ["infinite-medium", "tiny"], "convergence": ["convergence", "tiny"],
    "refine-reference": ["refine-reference", "tiny"],
}


def _typed_flags():
    """(verb, flag, nargs, bounds, is_integer) of every flag whose type carries bounds."""
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for verb, parser in sub.choices.items():
        for action in parser._actions:
            bounds = getattr(action.type, "bounds", None)
            if bounds and action.option_strings:
                yield verb, action.option_strings[0], action.nargs, bounds, action.type.__name__ == "integer"


def _probe_values(bounds, is_integer):
    lo, hi = bounds
    below = lo - 1 if is_integer else (lo - 1.0 if lo == 0 else lo - abs(lo))
    values = [str(below), str(hi + 1 if is_integer else hi * 2 + 1), "abc"]
    values.append("1.5" if is_integer else "nan")
    return values


def _flag_cases():
    for verb, flag, nargs, bounds, is_integer in _typed_flags():
        for value in _probe_values(bounds, is_integer):
            n = nargs if isinstance(nargs, int) else 1
            yield pytest.param(BASE[verb] + [flag] + [value] * n, flag, id=f"{verb}{flag}={value}")


def _hand_cases():
    """(argv, fragment); ``{tmp}`` is the test's empty folder, ``{file}`` a file in it."""
    return [
        (["render", "tiny", "--renderer", "fastpath", "--width", "-5"], "--width"),
        (["render", "tiny", "--renderer", "fastpath", "--width", "20000"], "--width"),
        (["render", "tiny", "--renderer", "fastpath", "--width", "16384"], "--width"),
        (["render", "tiny", "--renderer", "groundtruth", "--seed", "-1"], "--seed"),
        (["render", "tiny", "--renderer", "groundtruth", "--spp", "0"], "--spp"),
        (["render", "tiny", "--renderer", "groundtruth", "--workers", "0"], "--workers"),
        (["render", "tiny", "--renderer", "groundtruth", "--spp", "10", "--passes", "3"], "multiple of"),
        (["render", "tiny", "--renderer", "fastpath", "--out", "{tmp}/x.json"], "--out"),
        (["render", "tiny", "--renderer", "fastpath", "--out", "{file}"], "is a file"),
        (["render", "tiny", "--renderer", "fastpath", "--out", "{file}/x.exr"], "is a file"),
        (["render", "tiny", "--renderer", "fastpath", "--out", "{file}/sub"], "is a file"),
        (["render", "tiny", "--renderer", "fastpath", "--sidecar-only"], "--sidecar-only"),
        (["render", "tiny", "--renderer", "groundtruth", "--out", "/proc/nowhere/x.exr"], "--out"),
        (["render", "tiny", "--renderer", "fastpath", "--epsilon", "-1"], "--epsilon"),
        (["render", "tiny", "--renderer", "groundtruth", "--weight-windows", "on"], "reference.weight_windows"),
        (["render", "tiny", "--renderer", "groundtruth", "--weight-windows", "yes"], "--weight-windows"),
        (["render", "tiny", "--renderer", "nope"], "--renderer"),
        (["render", "tiny"], "--renderer"),
        (["scene", "tiny", "--out", "{file}"], "is a file"),
        (["scene", "tiny", "--out", "{file}/sub"], "is a file"),
        (["scene", "tiny", "--out", "/proc/nowhere"], "--out"),
        (["compare", "tiny", "--out", "/sys/nowhere"], "--out"),
        (["sweep", "tiny", "--param", "epsilon", "--values", "0.1", "--out", "{file}"], "is a file"),
        (["ms-summary", "--out", "{tmp}/summary.txt"], "--out"),
        (["ms-summary", "--out", "{tmp}"], "is a directory"),
        (["report", "--results", "{file}"], "--results"),
        (["report", "--results", "{tmp}/missing"], "--results"),
        (["scene", "tiny", "--set", "strokes.5.intensity=3"], "strokes.5.intensity"),
        (["scene", "tiny", "--set", "strokes.0.nope=3"], "strokes[0].nope"),
        (["scene", "tiny", "--set", "camera.fov_deg=200"], "camera.fov_deg"),
        (["scene", "tiny", "--set", "camera.width=0"], "camera.width"),
        (["scene", "tiny", "--set", "fastpath.table_size=16.5"], "fastpath.table_size"),
        (["scene", "tiny", "--set", "fastpath.table_size=5000"], "fastpath.table_size"),
        (["scene", "tiny", "--set", "reference.seed=-1"], "reference.seed"),
        (["scene", "tiny", "--set", "reference.seed=4294967"], "reference.seed"),
        (["scene", "tiny", "--set", "reference.spp=0"], "reference.spp"),
        (["impostors", "fig5", "--set", "fastpath.impostors.c_dist=1.5"], "fastpath.impostors.c_dist"),
        (["scene", "tiny", "--set", "cloud.resolution=[2, 2]"], "cloud.resolution"),
        (["scene", "tiny", "--set", "cloud.resolution=[1024, 1024, 1024]"], "cloud.resolution"),
        (["scene", "tiny", "--set", "cloud.generator='file'"], "cloud.path"),
        (["scene", "tiny", "--set", "air.density=nan"], "air.density"),
        (["scene", "tiny", "--set", "air.haze_g=1.5"], "air.haze_g"),
        (["scene", "tiny", "--set", "oops"], "FIELD=VALUE"),
        (["scene", "tiny", "--set", "strokes.0.ratio=0"], "strokes[0].ratio"),
        (["scene", "tiny", "--set", "render.nope=1"], "render.nope"),
        (["impostors", "fig5", "--c-dist", "1.5", "--frames", "2"], "--c-dist"),
        (["compare", "fig7", "--frame", "0"], "frames with one: [2, 3"),  # no flash lit then
        (["compare", "fig7", "--frame", "40"], "[0, 39]"),
        (["compare", "tiny", "--frame", "1"], "[0, 0]"),  # no camera path: one frame
        (["scene", "nosuchpreset"], "nosuchpreset"),
        (["scene", "{tmp}/missing.toml"], "missing.toml"),
        (["scene", "{tmp}/missing-cloud.toml"], "cloud.path"),
        (["scene", "{tmp}/complex-cloud.toml"], "cloud.path"),
        (["sweep", "tiny", "--param", "table_size", "--values", "16.5"], "table_size"),
        (["sweep", "tiny", "--param", "epsilon", "--values", "0.1", "-1"], "fastpath.epsilon"),
        (["sweep", "tiny", "--param", "truncation", "--values", "0"], "fastpath.truncation"),
        (["sweep", "tiny", "--param", "c_dist", "--values", "0.1"], "experiments impostors"),
        (["sweep", "tiny", "--param", "nope", "--values", "0.1"], "--param nope"),
        (["compare", "tiny", "--width", "20", "--scattering", "single", "--out", "{tmp}/c"], "--render-reference"),
        (["cloud-study", "tiny", "--width", "20", "--ref-spp", "16", "--ref-passes", "1", "--out", "{tmp}/c"],
         "--render-reference"),
        (["impostors", "tiny", "--crossfade", "-1"], "--crossfade"),
        (["animate", "tiny", "--c-dist", "1"], "--c-dist"),
        (["nosuchverb"], "nosuchverb"),
        (["store-references", "nope"], "store-references nope"),
        (["refine-reference", "tiny", "--sampling", "vpl", "--into", "{tmp}/r"], "reference.sampling"),  # volpath's
        (["figures", "nope"], "figure 'nope'"),
        (["convergence", "tiny", "--passes", "4", "--calibrate-with", "3"], "--calibrate-with 3"),
        (["convergence", "tiny", "--passes", "16", "--group-passes", "8"], "--group-passes 8"),
        (["convergence", "tiny", "--estimator", "hybrid-kernel", "--passes", "2"], "--passes 2"),
        (["convergence", "tiny", "--estimator", "hybrid-kernel", "--spp", "1", "--passes", "4"], "--spp 1"),
        (["figures", "fig5", "--ms-estimator", "nope"], "--ms-estimator"),
        (["figures", "fig5", "--width", "180", "--ms-width", "50"], "--ms-width 50"),
        (["figures", "fig5", "--width", "180", "--ms-width", "360"], "--ms-width 360"),
        (["scene", "{file}"], "is not valid TOML"),
        (["scene", "{tmp}/complex.npy"], "complex.npy"),
    ]


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """An empty folder as the working directory, and the result and cache roots inside it: after a refused
    command, the only files there are those the case made beforehand."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "afile").write_text("x")
    np.save(work / "complex.npy", np.ones((4, 4, 4), dtype=np.complex64))
    (work / "missing-cloud.toml").write_text('[cloud]\ngenerator = "file"\npath = "nope.npy"\n')
    (work / "complex-cloud.toml").write_text('[cloud]\ngenerator = "file"\npath = "complex.npy"\n')
    monkeypatch.chdir(work)
    monkeypatch.setenv("TESTBED_RESULTS", str(work / "results"))
    monkeypatch.setenv("TESTBED_CACHE", str(work / "cache"))
    return work


def _refused(argv, fragment, sandbox, capsys):
    before = sorted(p.relative_to(sandbox) for p in sandbox.rglob("*"))
    argv = [a.format(tmp=sandbox, file=sandbox / "afile") for a in argv]
    try:
        rc = cli.main(argv)
    except SystemExit as e:  # argparse's own refusals
        rc = e.code
    out, err = capsys.readouterr()
    assert rc == 2, (argv, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("error: ") and fragment in err, err
    assert out == "", out
    assert sorted(p.relative_to(sandbox) for p in sandbox.rglob("*")) == before, "a refused command wrote files"


@pytest.mark.parametrize("argv,flag", list(_flag_cases()))
def test_a_typed_flag_out_of_range_is_refused_by_name(argv, flag, sandbox, capsys):
    _refused(argv, flag, sandbox, capsys)


@pytest.mark.parametrize("argv,fragment", _hand_cases(), ids=lambda x: " ".join(x) if isinstance(x, list) else None)
def test_bad_input_is_one_line_naming_the_field_and_writes_nothing(argv, fragment, sandbox, capsys):
    _refused(argv, fragment, sandbox, capsys)


def test_the_table_has_at_least_a_hundred_cases():
    assert len(list(_flag_cases())) + len(_hand_cases()) >= 100


def test_flag_ranges_are_those_of_the_scene_fields_they_alias():
    from experiments import cliargs
    from scene import spec
    assert cliargs.PIXELS == (1, spec.MAX_PIXELS) and cliargs.SEED == (0, spec.MAX_REFERENCE_SEED)
    assert cliargs.SPP == (1, spec.MAX_SPP)
    assert spec.MAX_REFERENCE_SEED * 1000 + 999 < 2**32  # every pass's seed is a 32-bit seed


def test_a_memory_estimate_names_what_fits(monkeypatch):
    from scene import memory
    monkeypatch.setattr(memory, "available_bytes", lambda: 8 * 2**30)
    with pytest.raises(memory.MemoryEstimateError, match=r"cloud\.resolution.*at most") as e:
        memory.check_cloud((512, 512, 512))
    assert e.value.field == "cloud.resolution"
    memory.check_cloud((128, 128, 128))  # fits in 8 GB
    with pytest.raises(memory.MemoryEstimateError, match=r"camera\.width"):
        memory.check_frame(16384, 16384)
    memory.check_frame(720, 480)


def test_the_module_entry_point_refuses_in_one_line(sandbox):
    """The same through ``python -m experiments`` in a subprocess (the one case that is not in-process)."""
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "experiments", "render", "tiny", "--renderer", "fastpath",
                        "--width", "0"], capture_output=True, text=True, timeout=120, cwd=sandbox)
    assert r.returncode == 2 and r.stderr == "error: --width: 0: must be an integer in [1, 16384]\n"
