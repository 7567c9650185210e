"""The HDR comparison page (experiments.viewer) in a real headless Chromium: it loads, its images decode, its
controls work, and it logs no console errors; the page's tone mapping is that of scene.colour_space."""

from pathlib import Path

import numpy as np
import pytest

from experiments.viewer import check, page, write_row_viewer

from ..conftest import REPO


def _row():
    rng = np.random.default_rng(3)
    ref = rng.gamma(2.0, 1.0, (12, 18, 3))
    return {"fastpath": ref * rng.uniform(0.7, 1.3, ref.shape), "mitsuba_single": ref}


def test_page_refuses_what_it_cannot_show():
    imgs = _row()
    with pytest.raises(ValueError, match="reference"):
        page("x", imgs, {k: k for k in imgs}, 1.0, "nope")
    with pytest.raises(ValueError, match="one shape"):
        page("x", {**imgs, "small": np.ones((2, 2, 3))}, {}, 1.0, "fastpath")


def test_viewer_works_in_chromium(chromium, tmp_path):
    imgs = _row()
    p = write_row_viewer(tmp_path / "row.html", "a row", imgs, {"fastpath": "fast path", "mitsuba_single": "Mitsuba"},
                         0.3, "mitsuba_single")
    res = check(p, tmp_path / "shot.png")
    assert res["ok"], res
    assert (tmp_path / "shot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_viewer_draws_what_to_display_draws(chromium, tmp_path):
    """The canvas's pixels at the page's exposure against scene.colour_space.to_display (8-bit rounding)."""
    from experiments.browser import Page
    from scene.colour_space import to_display
    img = _row()["mitsuba_single"]
    p = write_row_viewer(tmp_path / "row.html", "a row", {"a": img}, {"a": "a"}, 0.3, "a")
    with Page(p.as_uri()) as pg:
        px = pg.evaluate("Array.from(document.getElementById('view').getContext('2d')"
                         ".getImageData(0, 0, 18, 12).data)")
        assert not pg.errors
    got = np.asarray(px, dtype=np.float64).reshape(12, 18, 4)[..., :3]
    np.testing.assert_allclose(got, np.round(255 * to_display(img, 0.3)), atol=1.0)


def test_a_closed_page_leaves_no_browser_and_no_profile(chromium, tmp_path):
    """Chromium's helpers outlive the browser and write into its profile unless their group is stopped: the
    profile's removal then failed with 'Directory not empty'."""
    from experiments.browser import Page
    p = write_row_viewer(tmp_path / "row.html", "a row", _row(), {"fastpath": "f", "mitsuba_single": "m"}, 0.3,
                         "mitsuba_single")
    for _ in range(3):
        with Page(p.as_uri()) as pg:
            profile, group = Path(pg._profile.name), pg._proc.pid
        assert not profile.exists()
        assert _group_gone(group, seconds=5.0)  # its last helpers are killed, and gone within seconds


def _group_gone(group: int, seconds: float) -> bool:
    """Whether no process of ``group`` is left within ``seconds``."""
    import os
    import time
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def test_committed_figure_viewers_work(chromium, tmp_path):
    pages = sorted((REPO / "results" / "figures").glob("*/viewer/*.html"))
    assert pages, "no committed viewer pages: run python -m experiments figures all"
    res = check(pages[0])
    assert res["ok"], res


def test_large_rows_are_box_filtered_to_fit():
    from experiments.viewer import MAX_PIXELS, fit
    big = {"a": np.ones((480, 720, 3)), "b": np.zeros((480, 720, 3))}
    small, f = fit(big)
    assert f == 2 and small["a"].shape == (240, 360, 3) and small["a"].shape[0] * small["a"].shape[1] <= MAX_PIXELS
    same, f1 = fit(_row())
    assert f1 == 1 and same["fastpath"].shape == (12, 18, 3)
