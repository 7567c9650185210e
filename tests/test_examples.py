"""The README's API example runs as written (on tiny, against its stored reference, rendering nothing)."""

import runpy
import sys

from .conftest import REPO


def test_render_and_compare_example(monkeypatch, tmp_path, capsys, gl_ctx):
    import groundtruth.reference as R
    monkeypatch.setenv("TESTBED_CACHE", str(tmp_path))
    monkeypatch.setattr(R, "_render", lambda *a, **k: (_ for _ in ()).throw(AssertionError("rendered a reference")))
    monkeypatch.setattr(sys, "argv", ["render_and_compare.py", "tiny"])
    runpy.run_path(str(REPO / "examples" / "render_and_compare.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert out.startswith("tiny: fast path") and "relative MSE" in out
