"""A damaged cache is detected and made again, bitwise equal to a clean render; one reference key, one render.

Each damage (random bytes, truncation, a pass copied over another, a foreign sidecar) is applied to a copy
of one clean render's cache folder; :func:`groundtruth.reference.reference` must move it aside and return
the clean image bit for bit.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import scene
from groundtruth.reference import ReferenceSettings, reference
from scene.integrity import read_checked, write_checked

from ..conftest import REPO


@pytest.fixture(scope="module")
def clean(tiny_scene, tmp_path_factory):
    """A 16×12, 8-spp, 2-pass reference of tiny in a private cache: (storm, settings, cache root, folder)."""
    import drjit as dr
    import mitsuba as mi
    if not dr.has_backend(dr.JitBackend.LLVM):
        pytest.skip("Dr.Jit's LLVM backend is missing")
    mi.set_variant("llvm_ad_rgb")
    cache = tmp_path_factory.mktemp("clean-cache")
    old = os.environ.get("TESTBED_CACHE")
    os.environ["TESTBED_CACHE"] = str(cache)
    try:
        storm = scene.build_storm(scene.with_overrides(tiny_scene, {"camera.width": 16, "camera.height": 12}))
        st = ReferenceSettings(spp=8, passes=2, width=16, height=12, integrator="equiangular",
                               variant="llvm_ad_rgb")
        ref = reference(storm, st, progress=False)
    finally:
        os.environ.pop("TESTBED_CACHE") if old is None else os.environ.update(TESTBED_CACHE=old)
    return storm, st, cache, ref


def _random_bytes(p):
    b = bytearray(p.read_bytes())
    mid = len(b) // 2
    b[mid:mid + 64] = np.random.default_rng(1).integers(0, 256, 64, dtype=np.uint8).tobytes()
    p.write_bytes(bytes(b))


def _truncate(p):
    p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 3])


def _swap_passes(folder):
    shutil.copyfile(folder / "passes" / "pass-0001.exr", folder / "passes" / "pass-0000.exr")
    shutil.copyfile(folder / "passes" / "pass-0001.json", folder / "passes" / "pass-0000.json")


def _foreign_sidecar(p):
    side = json.loads(p.read_text())
    p.write_text(json.dumps({**side, "key": "0000000000000000-single-volpath-8spp-16x12-s0"}))


DAMAGE = {
    "mean random bytes": lambda d: _random_bytes(d / "mean.exr"),
    "mean truncated": lambda d: _truncate(d / "mean.exr"),
    "sidecar truncated": lambda d: _truncate(d / "sidecar.json"),
    "sidecar foreign": lambda d: _foreign_sidecar(d / "sidecar.json"),
    "pass random bytes": lambda d: (_random_bytes(d / "passes" / "pass-0001.exr"), (d / "mean.exr").unlink()),
    "pass truncated": lambda d: (_truncate(d / "passes" / "pass-0000.exr"), (d / "mean.exr").unlink()),
    "pass sidecar truncated": lambda d: (_truncate(d / "passes" / "pass-0001.json"), (d / "mean.exr").unlink()),
    "pass copied over another": lambda d: (_swap_passes(d), (d / "mean.exr").unlink()),
    "pass image copied, its sidecar kept": lambda d: (
        shutil.copyfile(d / "passes" / "pass-0001.exr", d / "passes" / "pass-0000.exr"), (d / "mean.exr").unlink()),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_damage_is_detected_moved_aside_and_made_again_bitwise(damage, clean, tmp_path, monkeypatch, caplog):
    storm, st, cache, ref = clean
    mine = tmp_path / "cache"
    shutil.copytree(cache, mine)
    monkeypatch.setenv("TESTBED_CACHE", str(mine))
    folder = mine / "references" / ref.path.name
    DAMAGE[damage](folder)
    with caplog.at_level("WARNING", logger="testbed"):
        again = reference(storm, st, progress=False)
    assert "moved to" in caplog.text, "the damage was not reported"
    assert list(folder.rglob("corrupt/*")), "the damaged files were not kept aside"
    np.testing.assert_array_equal(again.mean, ref.mean)
    np.testing.assert_array_equal(again.variance, ref.variance)
    assert (folder / "mean.exr").read_bytes() == (ref.path / "mean.exr").read_bytes()


def test_a_clean_cache_is_served_as_it_is(clean, tmp_path, monkeypatch, caplog):
    storm, st, cache, ref = clean
    monkeypatch.setenv("TESTBED_CACHE", str(cache))
    with caplog.at_level("WARNING", logger="testbed"):
        again = reference(storm, st, allow_render=False)
    assert caplog.text == "" and again.passes_rendered == 0
    np.testing.assert_array_equal(again.mean, ref.mean)


def test_checked_files_detect_damage_and_foreign_settings(tmp_path, caplog):
    p = tmp_path / "t.npz"
    write_checked(p, lambda q: np.savez(q, a=np.arange(4)), {"key": "k1"})
    assert read_checked(p, lambda q: np.load(q)["a"].sum(), {"key": "k1"}) == 6
    assert read_checked(p, lambda q: 1, {"key": "k2"}) is None and not p.exists()  # foreign: moved aside
    write_checked(p, lambda q: np.savez(q, a=np.arange(4)), {"key": "k1"})
    _random_bytes(p)
    assert read_checked(p, lambda q: 1, {"key": "k1"}) is None and not p.exists()
    assert len(list((tmp_path / "corrupt").iterdir())) == 4  # two entries, each with its sidecar


LOCKED_RENDER = textwrap.dedent("""
    import json, sys
    import scene
    from groundtruth.reference import ReferenceSettings, reference
    from experiments.presets import load_scene
    s = scene.with_overrides(load_scene("tiny"), {"camera.width": 16, "camera.height": 12})
    ref = reference(scene.build_storm(s), ReferenceSettings(spp=8, passes=4, width=16, height=12,
                    integrator="equiangular", variant="llvm_ad_rgb"), progress=False)
    print(json.dumps({"rendered": ref.passes_rendered, "sum": float(ref.mean.sum())}))
""")


def test_two_processes_render_one_reference_once(tmp_path):
    """Two processes ask for the same missing reference at once: one renders it, the other waits for the
    lock and reads the result."""
    env = {**os.environ, "TESTBED_CACHE": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", LOCKED_RENDER], cwd=REPO, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [e for _, e in outs]
    res = [json.loads(o.strip().splitlines()[-1]) for o, _ in outs]
    assert sorted(r["rendered"] for r in res) == [0, 4]
    assert res[0]["sum"] == res[1]["sum"]


def test_a_damaged_resume_row_is_moved_aside_and_made_again(tmp_path, caplog):
    from scene.atomic import write_json
    from scene.integrity import read_json
    row = tmp_path / "points" / "epsilon=0.2.json"
    write_json(row, {"value": 0.2})
    assert read_json(row) == {"value": 0.2} and read_json(tmp_path / "absent.json") is None
    _truncate(row)
    with caplog.at_level("WARNING", logger="testbed"):
        assert read_json(row) is None
    assert not row.exists() and list((row.parent / "corrupt").iterdir()) and "unreadable" in caplog.text
