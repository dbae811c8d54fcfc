"""The interactive path's engine: `operators.job.CalculationJob` (worker thread, progress, cancel, errors).

In the bpy module a modal operator never gets timer events, so the modal operator's
logic lives in this plain class (and `CalculationSession`, tested in test_calculate.py);
the modal handler only forwards ESC and timer ticks to it.
"""

import threading
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")


@pytest.fixture
def mods(build):
    class M:
        job = build.module("operators.job")
        api = build.module("solver.api")
        scene = build.module("solver.scene")
        scenes = build.module("solver.scenes")
        photometry = build.module("solver.photometry")

    return M


def tiny_scene(mods):
    s = mods.scene
    tri = mods.scenes.rectangle([0, 0, 0], [4, 0, 0], [0, 4, 0])
    points = s.CalculationPoints([[1.0, 1.0, 0.0], [2.0, 2.0, 0.0]], [[0, 0, 1.0], [0, 0, 1.0]])
    lum = s.Luminaire("l", (2.0, 2.0, 2.0), mods.photometry.Isotropic(100.0))
    return s.Scene(s.Surfaces(tri, 0.5, 0, ("floor",)), points, (lum,))


def stepping(steps=20, delay=0.01, fail_at=None, error=None):
    """A fake solver: reports progress in steps, checks cancel, optionally fails."""

    def calculate(scene, settings, control):
        for k in range(steps):
            time.sleep(delay)
            if fail_at is not None and k == fail_at:
                raise error
            control.report((k + 1) / steps, f"step {k + 1}")
        return {"value": 42}

    return calculate


def test_runs_in_a_worker_thread_with_increasing_progress(mods):
    seen_threads = []

    def calculate(scene, settings, control):
        seen_threads.append(threading.current_thread())
        return stepping(steps=25, delay=0.01)(scene, settings, control)

    job = mods.job.CalculationJob(None, None, calculate=calculate)
    assert job.poll().state is mods.job.JobState.PENDING
    job.start()
    fractions = []
    while not job.wait(0.005):
        st = job.poll()
        if st.state is mods.job.JobState.DONE:
            break  # it finished between wait() and poll() (a loaded machine): not an error
        assert st.state is mods.job.JobState.RUNNING
        fractions.append(st.fraction)
    assert seen_threads and seen_threads[0] is not threading.main_thread()
    assert len(fractions) >= 3 and fractions == sorted(fractions) and fractions[-1] > fractions[0]
    st = job.poll()
    assert st.state is mods.job.JobState.DONE and st.fraction == 1.0 and st.elapsed_s > 0
    assert job.result == {"value": 42} and job.error is None
    with pytest.raises(RuntimeError, match="already started"):
        job.start()


def test_cancel_stops_the_solver_and_drops_the_result(mods):
    job = mods.job.CalculationJob(None, None, calculate=stepping(steps=10_000, delay=0.001)).start()
    time.sleep(0.05)
    job.cancel()
    assert job.poll().message in ("cancelling", "cancelled")
    assert job.wait(5.0), "the worker did not stop after cancel"
    st = job.poll()
    assert st.state is mods.job.JobState.CANCELLED and st.fraction < 1.0
    assert job.result is None


def test_cancel_after_the_solver_finished_still_cancels(mods):
    release = threading.Event()

    def calculate(scene, settings, control):
        release.wait(5)
        return "result"  # never checks control again

    job = mods.job.CalculationJob(None, None, calculate=calculate).start()
    job.cancel()
    release.set()
    job.wait(5)
    assert job.state is mods.job.JobState.CANCELLED and job.result is None


def test_cancel_before_start(mods):
    job = mods.job.CalculationJob(None, None, calculate=stepping())
    job.cancel()
    assert job.state is mods.job.JobState.CANCELLED and job.wait(0)


def test_solver_errors_become_messages(mods):
    err = mods.scene.SceneError("luminaire 'Spot': orientation is mirrored (negative scale)")
    job = mods.job.CalculationJob(None, None, calculate=stepping(fail_at=3, error=err)).start()
    job.wait(5)
    st = job.poll()
    assert st.state is mods.job.JobState.FAILED
    assert job.error == "luminaire 'Spot': orientation is mirrored (negative scale)" == st.message
    assert job.error_traceback is None and job.result is None


def test_unexpected_errors_are_internal_errors_with_traceback(mods, capsys):
    job = mods.job.CalculationJob(None, None, calculate=stepping(fail_at=1, error=ZeroDivisionError("boom")))
    job.start().wait(5)
    assert job.state is mods.job.JobState.FAILED
    assert job.error.startswith("internal error in the solver: ZeroDivisionError: boom")
    assert "ZeroDivisionError" in job.error_traceback
    assert "Lucerna: calculation failed" in capsys.readouterr().err


def test_real_solver_in_thread_equals_direct_call(mods):
    scene = tiny_scene(mods)
    settings = mods.api.CalculationSettings(method="direct")
    job = mods.job.CalculationJob(scene, settings).start()
    assert job.wait(30)
    assert job.state is mods.job.JobState.DONE
    expected = mods.api.calculate(scene, settings)
    np.testing.assert_array_equal(job.result.illuminance_lux, expected.illuminance_lux)
    # the inverse-square law, independently: I cos / r^2 with I = 100 cd
    d = np.array([[1.0, 1.0, 2.0], [0.0, 0.0, 2.0]])
    r = np.linalg.norm(d, axis=1)
    np.testing.assert_allclose(job.result.illuminance_lux, 100.0 * (d[:, 2] / r) / r**2, rtol=1e-9)


def test_real_solver_error_and_run_synchronously(mods):
    scene = tiny_scene(mods)
    bad = mods.api.CalculationSettings(method="local_estimation", photons=10)
    job = mods.job.CalculationJob(scene, bad).run()
    assert job.state is mods.job.JobState.FAILED and "photon count 10" in job.error
