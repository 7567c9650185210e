"""Executors (issue #11): a local process pool and a local Ray instance give the files an in-process run gives;
a worker that dies costs only its task."""

import os
from pathlib import Path

import numpy as np
import pytest

import scene
from experiments.executors import LocalExecutor, Task, make_executor
from scene.exr import read_exr


def _die_once(marker: str, value: int) -> int:
    """A task whose first attempt kills its worker process (as an out-of-memory kill would)."""
    if not os.path.exists(marker):
        Path(marker).write_text("died")
        os._exit(1)
    return value * 10


def _square(x: int) -> int:
    return x * x


def test_local_pool_retries_a_dead_worker(tmp_path):
    ex = LocalExecutor(workers=2)
    try:
        tasks = [Task("die", _die_once, (str(tmp_path / "marker"), 4))] + [Task(f"sq{i}", _square, (i,)) for i in range(5)]
        got = {t.key: r for t, r in ex.run(tasks)}
    finally:
        ex.close()
    assert got == {"die": 40, **{f"sq{i}": i * i for i in range(5)}}


def test_bad_executor_options():
    with pytest.raises(ValueError, match="--address"):
        make_executor("ray", None)
    with pytest.raises(ValueError, match="--executor"):
        make_executor("slurm")


def _reference(tmp_path, monkeypatch, name, executor):
    from groundtruth.reference import ReferenceSettings, reference
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path / name))
    st = scene.build_storm(scene.load(Path(__file__).resolve().parents[2] / "experiments" / "scenes" / "tiny.toml"))
    r = reference(st, ReferenceSettings(spp=16, passes=4, width=16, height=12, integrator="equiangular"),
                  progress=False, executor=executor)
    return read_exr(r.path / "mean.exr"), r


def _same(a, b):
    (ma, la), (mb, lb) = a, b
    assert np.array_equal(ma, mb) and np.array_equal(la["variance"], lb["variance"])


def test_reference_passes_in_a_local_pool_equal_inline(tmp_path, monkeypatch, mitsuba_variant):
    if mitsuba_variant != "llvm_ad_rgb":
        pytest.skip("one variant is enough: the pool's workers pick their own")
    inline, _ = _reference(tmp_path, monkeypatch, "inline", None)
    ex = LocalExecutor(workers=2)
    try:
        pooled, r = _reference(tmp_path, monkeypatch, "pool", ex)
    finally:
        ex.close()
    _same(inline, pooled)
    assert r.sidecar["executor"]["workers"] == 2


@pytest.fixture(scope="module")
def ray_executor():
    ray = pytest.importorskip("ray", reason="Ray is an optional dependency: pip install '.[ray]'")
    from experiments.executors import RayExecutor
    ex = RayExecutor("local", workers=2)
    yield ex
    ray.shutdown()


def test_ray_reference_equals_inline(tmp_path, monkeypatch, mitsuba_variant, ray_executor):
    """Fixed seeds: the merged mean and variance files of a Ray render are those of an in-process one."""
    if mitsuba_variant != "llvm_ad_rgb":
        pytest.skip("one variant is enough: Ray's workers pick their own")
    inline, _ = _reference(tmp_path, monkeypatch, "inline", None)
    distributed, r = _reference(tmp_path, monkeypatch, "ray", ray_executor)
    _same(inline, distributed)
    assert r.sidecar["executor"]["executor"] == "ray"


def test_ray_fastpath_points_equal_inline(tiny_scene, ray_executor):
    """Sweep points rendered by Ray workers are bitwise those of a local pool's worker. (Not of this process:
    a second GL context here would become current under the session's ``gl_ctx``.)"""
    from experiments.tasks import fastpath_point
    texts = [scene.with_overrides(tiny_scene, {"fastpath.epsilon": e}) for e in (0.0, 1.0)]
    tasks = [Task(f"epsilon={i}", fastpath_point, (t, 32, 24)) for i, t in enumerate(texts)]
    local = LocalExecutor(workers=1)
    try:
        here = {t.key: r for t, r in local.run(tasks)}
    finally:
        local.close()
    there = {t.key: r for t, r in ray_executor.run(tasks)}
    for k in here:
        assert np.array_equal(here[k]["view"], there[k]["view"])
        assert np.array_equal(here[k]["transmittance"], there[k]["transmittance"])
    assert not np.array_equal(here["epsilon=0"]["view"], here["epsilon=1"]["view"])


def _touch_later(marker: str, seconds: float) -> str:
    """A task that writes ``marker`` after ``seconds``: it went on computing if the file appears."""
    import time
    time.sleep(seconds)
    Path(marker).write_text("ran on")
    return marker


def test_ray_abort_cancels_the_runs_unfinished_tasks(tmp_path, ray_executor):
    """An interrupted run's tasks on the cluster end with it (``close(abort=True)``), as the local pool's do."""
    import time
    marker = tmp_path / "marker"
    run = ray_executor.run([Task("quick", _square, (3,)), Task("slow", _touch_later, (str(marker), 3.0))])
    assert next(run)[1] == 9
    ray_executor.close(abort=True)
    time.sleep(6.0)
    assert not marker.exists()


def _children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def test_sigterm_ends_the_pool_workers_with_the_run(tmp_path):
    """SIGTERM to a verb rendering in a local pool: it exits with 143 and its workers end with it (they went on
    computing passes for a run that was over)."""
    import signal
    import subprocess
    import sys
    import time

    from ..conftest import REPO
    err = (tmp_path / "stderr").open("w")
    proc = subprocess.Popen([sys.executable, "-m", "experiments", "render", "tiny", "--renderer", "groundtruth",
                             "--executor", "local", "--workers", "2", "--spp", "65536", "--passes", "2",
                             "--width", "32", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out")],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)
    workers = []
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(workers) < 2 and proc.poll() is None:
            time.sleep(0.5)
            workers = [c for c in _children(proc.pid) if _is_worker(c)]
        assert len(workers) >= 2, "the pool's workers did not start"
        time.sleep(2.0)  # into their passes
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 143, (tmp_path / "stderr").read_text()
        end = time.time() + 15
        while time.time() < end and any(_is_worker(w) for w in workers):
            time.sleep(0.2)
        assert not any(_is_worker(w) for w in workers), "a worker outlived the run"
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in workers:  # whatever is left of a failed run
            if _is_worker(w):
                os.kill(w, signal.SIGKILL)
        proc.wait(10)
        err.close()


def _is_worker(pid: int) -> bool:
    """Whether ``pid`` is a live (not zombie) process pool worker (a spawned interpreter)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        return state != "Z" and "spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return False
