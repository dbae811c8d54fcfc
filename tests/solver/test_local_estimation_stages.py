"""A prepared local estimation run in stages (solver.local_estimation.PreparedLocalEstimation, the
automatic method's pilots and final run): a stage that goes on from batches done before is the
very run that computes them all, and a stage cannot change what shapes the tables."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.control import RunControl
from solver.local_estimation import LocalEstimationSettings, PreparedLocalEstimation, local_estimation
from solver.scenes import sobolev_planes


def test_a_stage_going_on_from_done_batches_equals_the_whole_run():
    scene = sobolev_planes(radii_m=np.arange(0.0, 2.0001, 0.5))
    s = LocalEstimationSettings(photons_per_batch=3000, min_batches=8, max_batches=8, seed=4, threads=2)
    whole = local_estimation(scene, s)
    with PreparedLocalEstimation(scene, s, RunControl()) as prep:
        first = prep.run(dataclasses.replace(s, min_batches=2, max_batches=2), RunControl())
        assert first.batches == 2
        rest = prep.run(s, RunControl(), known=first.batch_values)
        # another seed and batch size on the same prepared run: other batches, the same direct light
        other = prep.run(dataclasses.replace(s, photons_per_batch=5000, seed=9), RunControl())
        with pytest.raises(ValueError, match="may change only"):
            prep.run(dataclasses.replace(s, roulette=4.0), RunControl())
    np.testing.assert_array_equal(rest.illuminance_lux, whole.illuminance_lux)
    np.testing.assert_array_equal(rest.standard_error_lux, whole.standard_error_lux)
    np.testing.assert_array_equal(rest.batch_reflected_lux[:2], first.batch_reflected_lux)
    assert rest.photons == whole.photons and rest.pairs == whole.pairs
    np.testing.assert_array_equal(other.direct_lux, whole.direct_lux)
    assert not np.array_equal(other.reflected_lux, whole.reflected_lux)
    assert other.photons == 8 * 5000
