"""The photon map's hooks for the automatic method (solver.photon_map: `checkpoint`,
`setup_checkpoint`, `direct_lux`): a run that reports to its checkpoints and takes its direct
light from outside is the very run without them, and a checkpoint that raises stops it (the
set-up one before any photon is traced)."""

from __future__ import annotations

import numpy as np
import pytest

from solver import photon_map as pm
from solver.api import CalculationSettings, calculate
from solver.scenes import sobolev_planes


def test_checkpoint_and_handed_over_direct_light_change_nothing():
    scene = sobolev_planes(radii_m=np.arange(0.0, 2.0001, 0.5))
    s = CalculationSettings(method="photon_map", photons=40_000, seed=2, extra={"photons_per_pass": 10_000, "min_passes": 1})
    plain = pm.calculate(scene, s)
    direct = calculate(scene, CalculationSettings(method="direct")).illuminance_lux
    seen, setup = [], []
    hooked = pm.calculate(scene, s, direct_lux=direct, checkpoint=seen.append, setup_checkpoint=setup.append)
    np.testing.assert_array_equal(hooked.illuminance_lux, plain.illuminance_lux)
    np.testing.assert_array_equal(hooked.standard_error_lux, plain.standard_error_lux)
    # after every pass (from min_passes on) but the last, with what the run has measured so far
    assert [i["passes"] for i in seen] == [1, 2, 3]
    assert all(i["photons_per_pass"] == 10_000 and i["max_passes"] == 4 for i in seen)
    assert seen[0]["standard_error_lux"].shape == plain.illuminance_lux.shape
    assert np.all(seen[0]["standard_error_lux"] > seen[-1]["standard_error_lux"])
    # once, before pass 1: the sites a pass estimates at are the gather cells of every record
    (info,) = setup
    side = hooked.stats["gather_side"]
    assert info["records"] == hooked.stats["records"] and info["sites"] == info["records"] * side * side
    assert info["photons_per_pass"] == 10_000 and info["probe_directions"] == pm.PhotonMapSettings.boundary_directions

    class Stop(Exception):
        pass

    def stop(info):
        raise Stop()

    with pytest.raises(Stop):
        pm.calculate(scene, s, checkpoint=stop)
    traced = []
    real_trace = pm.PhotonTracer.trace

    def trace(self, *a, **k):
        traced.append(1)
        return real_trace(self, *a, **k)

    pm.PhotonTracer.trace = trace
    try:
        with pytest.raises(Stop):
            pm.calculate(scene, s, setup_checkpoint=stop)
    finally:
        pm.PhotonTracer.trace = real_trace
    assert traced == []  # stopped before pass 1's photons
