"""The learned skill on the MuJoCo Panda: convergence, goal switching, push recovery."""

import numpy as np
import pytest

pytest.importorskip("sdsrm.skill", reason="sdsrm.skill is not importable")

from bounds import JOB_S  # noqa: E402

from app.robot import STACK_MOVED_GOAL_P  # noqa: E402
from app.robot.simlink import SimLink  # noqa: E402
from app.teaching.main import default_demos  # noqa: E402
from app.teaching.session import Session  # noqa: E402
from app.teaching.storage import DemoStore  # noqa: E402
from sdsrm.manifolds import quat_angle  # noqa: E402

GOAL_P = np.array([0.474, 0.185, 0.155])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    store = DemoStore(tmp_path_factory.mktemp("demos"))
    for d in default_demos():
        store.add(d)
    s = Session(store, SimLink(), auto_play=False)
    assert s.train().ok
    assert s.job.wait(JOB_S) and s.job.status == "done", s.job.message
    return s


def run(s, seconds):
    for _ in range(int(seconds / 0.02)):
        s.advance(0.02)


def test_default_demos_reach_the_stacking_pose():
    demos = default_demos()
    assert len(demos) == 3
    starts = np.array([d.p[0] for d in demos])
    # app.experiments.stacking.NOMINAL_STARTS, jittered: at least 11 cm apart
    assert np.min(np.linalg.norm(starts[:, None] - starts[None], axis=2) + 10 * np.eye(3)) > 0.10
    q_g = np.array([-0.520, 0.542, 0.442, 0.491]) / np.linalg.norm([-0.520, 0.542, 0.442, 0.491])
    for d in demos:
        assert np.linalg.norm(d.p[-1] - GOAL_P) < 0.003
        assert quat_angle(d.q[-1], q_g) < 0.01
        chord = np.linalg.norm(d.p[-1] - d.p[0])
        length = np.sum(np.linalg.norm(np.diff(d.p, axis=0), axis=1))
        assert length > 1.08 * chord  # curved, not straight lines


def test_reproduction_converges_on_the_sim(trained):
    s = trained
    assert s.play("first demo").ok
    run(s, 9.0)
    pb = s.playback
    assert pb.phase == "running" and pb.converged, pb.message
    p, q = s.sim.ee_pose()
    assert np.linalg.norm(p - s.goal_p) < 0.004
    tr = pb.trace.arrays()
    assert np.max(np.linalg.norm(tr["p_des"] - tr["p_act"], axis=1)) < 0.05
    s.stop()


def test_goal_switch_and_push(trained):
    s = trained
    s.play("current pose")
    run(s, 0.5)
    new_p = STACK_MOVED_GOAL_P.copy()  # the paper's switched goal
    s.set_goal(new_p, s.goal_q)
    run(s, 8.0)
    p, _ = s.sim.ee_pose()
    assert np.linalg.norm(p - new_p) < 0.005
    s.push(np.array([0.0, 30.0, 0.0]), duration=0.3)
    run(s, 0.3)
    p_pushed, _ = s.sim.ee_pose()
    assert np.linalg.norm(p_pushed - new_p) > 0.01
    run(s, 4.0)
    p, _ = s.sim.ee_pose()
    assert np.linalg.norm(p - new_p) < 0.005
    s.reset_goal()
    s.stop()


def test_kinesthetic_recording_on_the_sim(tmp_path):
    s = Session(DemoStore(tmp_path), SimLink(), auto_play=False)
    p0, q0 = s.sim.ee_pose()
    assert s.start_recording().ok
    for i in range(101):  # drag the handle 15 cm in 2 s
        s.set_handle(p0 + np.array([0.0, 0.15, -0.05]) * min(i / 100, 1.0), q0)
        s.advance(0.02)
    run(s, 1.0)
    n = s.stop_recording()
    assert n.level == "success", n.text
    d = s.demos[-1]
    assert d.duration > 1.5 and np.allclose(np.diff(d.t), 0.02, atol=2e-3)
    assert np.linalg.norm(d.p[-1] - (p0 + [0.0, 0.15, -0.05])) < 0.01  # the hand followed the handle
    assert len(list(tmp_path.glob("demo-*.json"))) == 1


def test_negated_quaternion_demos_take_the_short_way(tmp_path):
    """q and -q are one rotation: demos stored as -q (one of them flipping sign half way) train the
    same skill, and the hand turns the short way to the goal."""
    from app.teaching.storage import bundle_to_bytes

    demos = default_demos()
    flipped = [d.copy(q=-d.q) for d in demos]
    half = len(flipped[1].q) // 2
    flipped[1].q[half:] *= -1.0
    s = Session(DemoStore(tmp_path), SimLink(), auto_play=False)
    assert s.import_bytes("negated.json", bundle_to_bytes(flipped)).ok
    assert s.train().ok
    assert s.job.wait(JOB_S) and s.job.status == "done", s.job.message
    assert s.play("first demo").ok
    q_start = demos[0].q[0]
    angles = []
    for _ in range(int(12.0 / 0.02)):
        s.advance(0.02)
        angles.append(s.sim.ee_pose()[1])
    p, q = s.sim.ee_pose()
    assert np.linalg.norm(p - GOAL_P) < 0.005
    assert quat_angle(q, demos[0].q[-1]) < 0.02
    # The hand's orientation path from the start of the skill: no long way round.
    path = np.array(angles[int(len(angles) * 0.25) :])
    turned = sum(quat_angle(a, b) for a, b in zip(path[:-1], path[1:]))
    assert turned < 1.5 * quat_angle(q_start, demos[0].q[-1]) + 0.2, f"turned {np.degrees(turned):.0f} deg"
    s.stop()
