"""The imitation warm start (hwround.training.imitation): returns and class weights by hand, what is
recorded from a teacher, that cloning a teacher makes the network decide as it does, and a run that starts
with it."""

import json

import numpy as np
import pytest

from hwround.baselines import make_policy
from hwround.config.schema import AlgorithmConfig, ImitationConfig, TrainConfig, TrainEvaluationConfig
from hwround.task.actions import OutputState
from hwround.training import build_model
from hwround.training.algorithms import env_factory
from hwround.training.imitation import Demonstrations, clone, collect_demonstrations, discounted_returns
from hwround.training.run import train

pytestmark = pytest.mark.processes

NP = int(OutputState.NOT_PERMITTED)


def test_discounted_returns_hand_values():
    # G_2 = -1; G_1 = 0.1 + 0.5 * -1 = -0.4; G_0 = 0 + 0.5 * -0.4 = -0.2
    assert discounted_returns(np.array([0.0, 0.1, -1.0]), 0.5) == pytest.approx([-0.2, -0.4, -1.0])


def test_class_weights_balance_the_output_states():
    demos = Demonstrations(
        np.zeros((4, 1, 1, 1), np.uint8),
        np.zeros((4, 1), np.float32),
        np.array([0, 0, 0, 1]),
        np.zeros(4, np.float32),
        1,
    )
    # 4 decisions, 3 states: w = 4 / count / 3 -> P 4/9, NP 4/3, Caution (absent) 0
    assert demos.class_weights() == pytest.approx([4 / 9, 4 / 3, 0.0])


@pytest.fixture(scope="module")
def small_task():
    return TrainConfig(name="imitation_test", level_mix=("medium",))


def test_recorded_decisions_are_the_teachers(small_task):
    env = env_factory(small_task)()
    cfg = ImitationConfig(teacher="wait", decisions=150, other_share=0.0)
    demos = collect_demonstrations(env, cfg, gamma=0.99, progress=False)
    assert len(demos) == 150 and (demos.action == NP).all()
    # waiting never reaches: every return is the discounted time-over (-1) with non-positive step rewards
    assert (demos.returns < 0).all() and demos.returns.min() >= -1.0 - 1e-6
    assert demos.image.dtype == np.uint8 and demos.image.shape[1:] == env.observation_space["image"].shape


def test_cloning_a_teacher_makes_the_network_decide_as_it_does(small_task):
    env = env_factory(small_task)()
    cfg = ImitationConfig(teacher="wait", decisions=200, epochs=2, learning_rate=1e-3, batch_size=32)
    demos = collect_demonstrations(env, cfg, gamma=0.99, progress=False)
    model = build_model(small_task)
    history = clone(model.policy, demos, cfg, vf_coef=0.5, progress=False)
    obs, _ = env.reset(seed=5)
    assert int(model.policy.predict(obs, deterministic=True)[0]) == NP
    assert history[-1]["accuracy"] == 1.0 and history[-1]["np_recall"] == 1.0


def test_a_run_with_a_warm_start_evaluates_it_first(tmp_path):
    cfg = TrainConfig(
        name="warm",
        algorithm=AlgorithmConfig(learners=1),
        level_mix=("low",),
        frames=300,
        checkpoint_every=1000,
        imitation=ImitationConfig(teacher="gap:5", decisions=200, epochs=1, dagger_rounds=1, dagger_decisions=100),
        evaluation=TrainEvaluationConfig(every=10_000, episodes=2, levels=("low",)),
    )
    folder = train(cfg, out=tmp_path, progress=False, command="test")
    summary = json.loads((folder / "imitation.json").read_text())
    assert summary["teacher"] == "gap:5" and summary["decisions"] == 300
    assert [r["driver"] for r in summary["rounds"]] == ["gap:5", "network"]
    assert 0.0 <= summary["rounds"][1]["epochs"][0]["accuracy"] <= 1.0
    evals = (folder / "evals.csv").read_text().splitlines()
    assert evals[1].startswith("0,")  # the warm start's own evaluation, at frame 0


def test_dagger_lets_the_student_drive_while_the_teacher_labels(small_task):
    env = env_factory(small_task)()
    cfg = ImitationConfig(teacher="wait", decisions=300, other_share=1.0)
    by_teacher = collect_demonstrations(env, cfg, gamma=0.99, progress=False)
    by_student = collect_demonstrations(env, cfg, gamma=0.99, progress=False, actor=make_policy("permitted"))
    assert (by_student.action == NP).all()  # the labels are the teacher's
    # waiting lasts the whole available time (140 decisions) and times out; entering at once ends sooner and
    # (in this seed's traffic) reaches at least once: the states and returns are the student's
    assert by_teacher.episodes == 3 and by_student.episodes > 3
    assert (by_teacher.returns < 0).all() and (by_student.returns > 0).any()
