"""Cloud grids: the procedural thundercloud, files, and the metaballs on them."""

import numpy as np
import pytest

import scene
from scene import SceneError
from scene.cloud import density_grid, load_grid, thundercloud
from scene.spec import CloudSpec


def test_generator_is_deterministic_in_its_seed():
    a = thundercloud(CloudSpec(seed=3, resolution=(24, 24, 16)))
    np.testing.assert_array_equal(a, thundercloud(CloudSpec(seed=3, resolution=(24, 24, 16))))
    assert not np.array_equal(a, thundercloud(CloudSpec(seed=4, resolution=(24, 24, 16))))
    assert a.dtype == np.float32 and a.min() >= 0 and a.max() <= 1.0


def test_size_knob_grows_the_cloud():
    small = np.count_nonzero(thundercloud(CloudSpec(size=0.6, resolution=(32, 32, 24))))
    big = np.count_nonzero(thundercloud(CloudSpec(size=1.2, resolution=(32, 32, 24))))
    assert big > 1.5 * small > 0


def test_fig5_has_about_1e5_metaballs(fig5_scene):
    storm = scene.build_storm(fig5_scene)
    assert 0.9e5 <= storm.n_metaballs <= 1.2e5
    # A thundercloud: the anvil is wider than the tower.
    occ = storm.grid > 0
    nz = occ.shape[2]
    width = lambda k: np.ptp(np.flatnonzero(occ[:, :, k].any(axis=1)))  # noqa: E731
    assert width(int(0.82 * nz)) > 1.3 * width(int(0.4 * nz))


def test_file_grids_are_loaded_and_checked(tmp_path):
    good = np.random.default_rng(0).random((5, 6, 7))
    np.save(tmp_path / "g.npy", good)
    np.testing.assert_allclose(load_grid(str(tmp_path / "g.npy")), good.astype(np.float32))
    for name, arr, msg in [("neg", -good, ">= 0"), ("nan", np.full((2, 2, 2), np.nan), "finite"),
                           ("flat", np.ones((3, 3)), "3-D")]:
        np.save(tmp_path / f"{name}.npy", arr)
        with pytest.raises(SceneError, match=msg):
            load_grid(str(tmp_path / f"{name}.npy"))
    with pytest.raises(SceneError, match="readable"):
        load_grid(str(tmp_path / "missing.npy"))


def test_no_cloud_is_empty():
    assert np.count_nonzero(density_grid(CloudSpec(generator="none"))) == 0


def test_metaballs_sit_at_voxel_centres_with_voxel_density(tiny_storm):
    c, q = tiny_storm.field.centres()
    assert len(q) == tiny_storm.n_metaballs
    idx = np.round((c - tiny_storm.field.origin) / tiny_storm.field.spacing - 0.5).astype(int)
    np.testing.assert_array_equal(q, tiny_storm.grid[tuple(idx.T)])
    assert tiny_storm.field.radius == tiny_storm.scene.cloud.metaball_radius
