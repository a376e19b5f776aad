"""The mode objects and what outlasts them, each on its own with the fake simulation."""

from typing import get_args

import numpy as np
import pytest
from fakes import GOAL_P, GOAL_Q, FakeSim, FakeSkill

from app.robot.defaults import RUNTIME
from app.teaching.modes import (
    FIRST_DEMO_START,
    HAND_START,
    START_WORDS,
    Action,
    HandleJog,
    IdleMode,
    ModeState,
    PlayingMode,
    RecordingMode,
    Refusal,
    SkillGoal,
    StartChoice,
    TrainingMode,
)
from app.teaching.playback import Playback
from app.teaching.recorder import Recorder
from app.teaching.training import TrainingJob


def _jog(sim):
    return HandleJog(
        sim,
        follow_stiffness=RUNTIME.hand_guiding_stiffness,
        hold_stiffness=RUNTIME.hold_stiffness,
        time_constant=RUNTIME.hand_guiding_time_constant_s,
    )


def _skill():
    skill = FakeSkill()
    skill.goal_position, skill.goal_orientation = GOAL_P.copy(), GOAL_Q.copy()
    return skill


def test_the_jog_follows_the_handle_softly_and_resets_to_the_hand():
    sim = FakeSim()
    jog = _jog(sim)
    p0 = sim.ee_pose()[0]
    jog.move_handle(p0 + [0.1, 0.0, 0.0], sim.ee_pose()[1])
    idle = IdleMode(jog)
    for _ in range(500):
        idle.before_step(sim.dt)
        sim.step()
        idle.after_step(sim)
    assert np.linalg.norm(sim.ee_pose()[0] - (p0 + [0.1, 0.0, 0.0])) < 1e-3
    assert np.allclose(np.diag(sim.K_p), RUNTIME.hand_guiding_stiffness[0])
    version = jog.version
    jog.hold_hand()
    assert jog.version == version + 1 and np.allclose(jog.handle_p, sim.ee_pose()[0])
    assert np.allclose(np.diag(sim.K_p), RUNTIME.hold_stiffness[0])
    assert idle.activity() == ("", None)


def test_recording_samples_the_hand_and_knows_when_it_is_too_long():
    sim = FakeSim()
    rec = RecordingMode(_jog(sim), Recorder(50.0), sim, max_duration_s=0.5)
    for _ in range(400):
        rec.before_step(sim.dt)
        sim.step()
        rec.after_step(sim)
    assert not rec.over_time() and rec.path().shape[1] == 3 and "samples" in rec.activity()[0]
    for _ in range(200):
        sim.step()
        rec.after_step(sim)
    assert rec.over_time()


def test_training_mode_reports_the_job():
    job = TrainingJob([], skill_factory=lambda **p: FakeSkill(**p))
    mode = TrainingMode(job)
    assert mode.activity() == (job.message, 0.0) and mode.name == "training"


def test_playing_marks_pushes_and_merges_goal_changes_of_one_drag():
    sim = FakeSim()
    playing = PlayingMode(Playback(_skill(), sim))
    for _ in range(100):
        sim.step()
        playing.after_step(sim)
    playing.mark_push(np.array([0.0, 30.0, 0.0]))
    playing.mark_goal_change(GOAL_P, GOAL_P + [0.01, 0.0, 0.0])
    playing.mark_goal_change(GOAL_P, GOAL_P + [0.02, 0.0, 0.0])  # the same drag: one mark
    assert [(m.kind, round(m.size, 3)) for m in playing.marks] == [("push", 30.0), ("goal", 0.03)]
    playing.stop("Stopped")
    assert not playing.playback.running and playing.final_trace is not None
    assert playing.trace() is playing.final_trace


def test_the_goal_follows_the_user_until_reset():
    skill, goal = _skill(), SkillGoal()
    assert goal.p is None and goal.learned is None
    goal.adopt(skill)
    np.testing.assert_allclose(goal.p, GOAL_P)
    moved = GOAL_P + [0.05, 0.0, 0.0]
    goal.choose(moved, GOAL_Q, skill)
    np.testing.assert_allclose(skill.goal_position, moved)
    another = _skill()
    goal.adopt(another)  # a new skill keeps the goal the user chose
    np.testing.assert_allclose(another.goal_position, moved)
    goal.reset(another)
    np.testing.assert_allclose(goal.p, GOAL_P)
    np.testing.assert_allclose(another.goal_position, GOAL_P)


def test_start_choices_are_values():
    assert START_WORDS == {"current pose": HAND_START, "first demo": FIRST_DEMO_START}
    assert StartChoice("demo", "demo-0001") == StartChoice("demo", "demo-0001")
    assert StartChoice("demo", "demo-0001") != StartChoice("demo", "demo-0002")


#: What each mode refuses, word for word; every action not listed is done.
REFUSALS: dict[str, dict[str, tuple[str, str]]] = {
    "idle": {"stop": ("info", "Nothing to stop")},
    "recording": {
        "record": ("info", "Already recording: drag the handle, then press Stop"),
        "train": ("warning", "Stop the recording before training"),
        "play": ("warning", "Stop the recording before playing"),
        "new skill": ("warning", "Wait until the recording ends"),
    },
    "training": {
        "record": ("warning", "Wait until training ends before recording"),
        "train": ("info", "Training is already running"),
        "play": ("warning", "Wait until training ends"),
        "play without a skill": ("warning", "Training is still running"),
        "stop": ("info", "Nothing to stop"),
        "new skill": ("warning", "Wait until the training ends"),
        "load skill": ("warning", "Wait until training ends"),
    },
    "playing": {},
}


def _modes() -> list[ModeState]:
    sim = FakeSim()
    return [
        IdleMode(_jog(sim)),
        RecordingMode(_jog(sim), Recorder(50.0), sim, max_duration_s=1.0),
        TrainingMode(TrainingJob([], skill_factory=lambda **p: FakeSkill(**p))),
        PlayingMode(Playback(_skill(), sim)),
    ]


@pytest.mark.parametrize("action", get_args(Action))
def test_each_mode_refuses_what_it_should_with_the_message_the_user_sees(action):
    modes = _modes()
    assert sorted(m.name for m in modes) == sorted(REFUSALS)
    for mode in modes:
        expected = REFUSALS[mode.name].get(action)
        assert mode.refusal(action) == (None if expected is None else Refusal(*expected)), (mode.name, action)


def test_the_refusal_table_names_only_actions():
    assert {a for table in REFUSALS.values() for a in table} <= set(get_args(Action))
    assert all(set(type(m).refusals) <= set(get_args(Action)) for m in _modes())
