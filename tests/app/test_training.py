"""The background training job: resampling, status, errors, and the real learner when present."""

import numpy as np
import pytest
from bounds import JOB_S
from fakes import FakeSkill

from app.teaching.storage import Demo
from app.teaching.training import TrainingJob, format_report, prepare_demos


def demo(n=200, dt=0.01, shift=0.0):
    t = np.arange(n) * dt
    s = t / t[-1]
    p = np.stack([0.3 + 0.2 * s + shift, 0.1 * np.sin(np.pi * s), 0.4 - 0.2 * s], axis=1)
    q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
    return Demo("d", t, p, q)


def test_prepare_resamples_to_common_dt():
    pos, ori, dt = prepare_demos([demo(), demo(n=300, dt=0.005, shift=0.01)], max_samples=120)
    assert max(len(p) for p in pos) <= 120
    assert len(pos) == len(ori) == 2
    np.testing.assert_allclose(pos[0][-1], demo().p[-1])
    np.testing.assert_allclose(np.linalg.norm(ori[1], axis=1), 1.0)
    assert dt >= 0.01


def test_prepare_rejects_empty():
    with pytest.raises(ValueError, match="no demonstration"):
        prepare_demos([])


def test_job_runs_in_background():
    done = []
    job = TrainingJob(
        [demo()], n_components=4, skill_factory=lambda **p: FakeSkill(delay=0.2, **p), on_done=done.append
    )
    job.start()
    assert job.status in ("queued", "running")
    assert job.wait(JOB_S)
    assert job.status == "done" and job.progress == 1.0 and done == [job]
    assert job.skill.n_components == 4
    assert "mm" in job.message and "s" in job.message


def test_wait_returns_after_the_callback_has_run():
    # The session applies the trained skill in the callback; a waiter must see it applied.
    import time

    seen = []

    def slow_callback(job):
        time.sleep(0.3)
        seen.append(job.status)

    job = TrainingJob([demo()], n_components=4, skill_factory=lambda **p: FakeSkill(**p), on_done=slow_callback)
    job.start()
    assert job.wait(JOB_S)
    assert seen == ["done"] and job.finished


def test_job_failure_is_caught():
    job = TrainingJob([demo()], skill_factory=lambda **p: FakeSkill(fail=True)).run()
    assert job.status == "failed" and "something is wrong" in job.message and job.skill is None


def test_format_report():
    text = format_report({"train_time_s": 0.5, "rmse_position_m": 0.004, "rmse_orientation_rad": 0.01, "n_demos": 3})
    assert "0.50 s" in text and "4.0 mm" in text and "0.57 deg" in text


def test_real_pose_skill_trains_on_default_demos():
    pytest.importorskip("sdsrm.skill", reason="sdsrm.skill is not importable")
    from app.teaching.main import default_demos

    demos = default_demos()
    job = TrainingJob(demos, n_components=6).run()
    assert job.status == "done", job.traceback
    assert job.report["train_time_s"] > 0.0
