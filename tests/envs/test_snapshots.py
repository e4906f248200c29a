"""Exact env copies (``copy.deepcopy``, ``snapshot()`` / ``restore()``, pickling) and the oracle built on them:
a copy stepped with the same actions has the original's future, stepping it leaves the original as it was, and
the oracle, whose plans are rollouts on copies, never crashes once it has committed to a plan."""

import copy
import pickle

import numpy as np
import pytest

from hwround.baselines import make_policy
from hwround.envs import MultiActiveVecEnv, RoundaboutInsertionEnv
from hwround.traffic import TrafficSimulator
from hwround.traffic.drivers.learned import passives_task

LEARNED = passives_task("passives_learned")


def _steps(env, actions):
    """(observation, reward, terminated, info's outcome) of each decision of ``actions`` (stopping at the end)."""
    out = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(int(a))
        out.append((obs["image"].copy(), obs["vector"].copy(), reward, terminated, info["outcome"]))
        if terminated or truncated:
            break
    return out


def _same(a, b) -> bool:
    return len(a) == len(b) and all(
        (x[0] == y[0]).all() and (x[1] == y[1]).all() and x[2:] == y[2:] for x, y in zip(a, b)
    )


@pytest.mark.parametrize(
    "how, scenario, level, task",
    [
        ("deepcopy", "train", "low", {}),
        ("deepcopy", "train", "medium", {}),
        ("deepcopy", "train", "high", {}),
        ("deepcopy", "campus", "high", {}),
        ("deepcopy", "random", "medium", {}),
        ("deepcopy", "train", "high", LEARNED),
        ("deepcopy", "train", "high", {"perception_noise": {"enabled": True}, "path_noise": {"enabled": True}}),
        ("snapshot", "campus", "medium", {}),
        ("pickle", "train", "high", {}),
        ("pickle", "train", "medium", LEARNED),
    ],
)
def test_a_copy_has_the_originals_future_over_whole_episodes(scenario, level, task, how):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": scenario, "level": level, **task}})
    rng = np.random.default_rng(1)
    env.reset(seed=2)
    _steps(env, rng.integers(0, 3, 15))  # mid-episode: traffic, memory and random draws under way
    clone = {
        "deepcopy": copy.deepcopy,
        "snapshot": RoundaboutInsertionEnv.snapshot,
        "pickle": lambda e: pickle.loads(pickle.dumps(e)),
    }[how](env)
    for _ in range(2):  # this episode to its end, then a whole next one in the running traffic
        actions = rng.integers(0, 3, 5000)  # more than any time limit holds
        copied = _steps(clone, actions)
        assert _same(copied, _steps(env, actions))
        assert copied[-1][3]  # each episode ran to its end
        seed = int(rng.integers(1000))
        env.reset(seed=seed, options={"keep_traffic": True})
        clone.reset(seed=seed, options={"keep_traffic": True})


def test_stepping_a_copy_leaves_the_original_unchanged():
    env = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    twin = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    env.reset(seed=5)
    twin.reset(seed=5)
    _steps(env, [2] * 10)
    _steps(twin, [2] * 10)
    clone = env.snapshot()
    _steps(clone, [0] * 400)  # the copy drives on, crashes or reaches
    actions = np.random.default_rng(0).integers(0, 3, 400)
    assert _same(_steps(env, actions), _steps(twin, actions))  # the original as if no copy had been taken


def test_restore_puts_an_env_back_as_often_as_asked():
    env = RoundaboutInsertionEnv(config={"task": {"level": "medium"}}, render_mode="rgb_array")
    env.reset(seed=1)
    _steps(env, [2] * 5)
    moment = env.snapshot()
    actions = np.random.default_rng(3).integers(0, 3, 400)
    first = _steps(env, actions)
    for _ in range(2):
        env.restore(moment)
        assert _same(_steps(env, actions), first)
    assert env.render().shape[2] == 3  # the env's own renderer stays
    with pytest.raises(TypeError, match="allowed: a snapshot\\(\\) of a RoundaboutInsertionEnv"):
        env.restore(object())


def test_a_simulator_copy_is_exact_and_shares_its_geometry(train):
    sim = TrafficSimulator(train, "high", seed=0)
    sim.run(60.0)
    clone = copy.deepcopy(sim)
    assert clone.roundabout is sim.roundabout and clone.table is sim.table and clone.vehicles is not sim.vehicles
    sim.run(60.0)
    clone.run(60.0)
    n = sim.n
    assert clone.n == n and np.array_equal(clone.vehicles.s[:n], sim.vehicles.s[:n])
    assert np.array_equal(clone.view.xy, sim.view.xy) and clone.log.finished == sim.log.finished


def test_copies_of_a_multi_active_env_are_exact():
    venv = MultiActiveVecEnv({"task": {"level": "high", "actives": 3}})
    venv.seed(0)
    venv.reset()
    env = venv.env
    clone = env.snapshot()
    actions = np.random.default_rng(0).integers(0, 3, (60, 3))
    for a in actions:
        r1, r2 = env.step_actives(a), clone.step_actives(a)
        assert [t["reward"] for t in r1] == [t["reward"] for t in r2]
    assert [a.outcome for a in env.actives] == [a.outcome for a in clone.actives]


# ------------------------------------------------------------------------------------------ the oracle


@pytest.mark.parametrize("level, task", [("low", {}), ("high", {}), ("high", LEARNED)])
def test_the_oracle_never_crashes_and_reaches_whenever_it_committed(level, task):
    env = RoundaboutInsertionEnv(config={"task": {"level": level, **task}})
    oracle = make_policy("oracle", env)
    assert not oracle.uses_observation
    env.set_observation_enabled(False)
    outcomes = []
    for episode in range(6):
        env.reset(seed=10 + episode, options={"keep_traffic": episode > 0})
        done = False
        while not done:
            _, _, done, _, info = env.step(oracle.act())
        plan = oracle.last_episode
        assert plan.rollouts >= 1
        # Exact copies: a committed plan's rollout is the episode's future, so it must reach.
        assert (plan.committed_plan is not None) == (info["outcome"] == "reach")
        outcomes.append(info["outcome"])
    assert "crash" not in outcomes


def test_the_oracle_beats_a_constant_where_a_constant_crashes():
    env = RoundaboutInsertionEnv(config={"task": {"level": "high"}})
    results = {}
    for spec in ("permitted", "oracle"):
        policy = make_policy(spec, env)
        outcomes = []
        for episode in range(8):
            env.reset(seed=episode)
            done = False
            while not done:
                _, _, done, _, info = env.step(policy.act())
            outcomes.append(info["outcome"])
        results[spec] = outcomes
    assert results["permitted"].count("crash") >= 1  # the seeds hold crashes to avoid
    assert results["oracle"].count("reach") > results["permitted"].count("reach")


@pytest.mark.parametrize("spec, message", [("oracle:0", "look_every = 0"), ("oracle:x", "invalid literal")])
def test_bad_oracle_specs(spec, message):
    with pytest.raises(ValueError, match=message):
        make_policy(spec)


def test_the_oracle_runs_under_the_protocol_and_names_itself(tmp_path):
    from hwround.evaluation import evaluate

    summaries, records = evaluate(["oracle"], "train", 3, levels=["high"], workers=1, progress=False)
    assert [r.outcome for r in records].count("crash") == 0 and summaries[-1].policy == "oracle"


def test_copies_and_the_oracle_on_a_lanelet2_map(tmp_path):
    pytest.importorskip("lanelet2")
    from hwround.scenarios import make_scenario
    from hwround.scenarios.lanelet import export_lanelet_map

    osm = str(export_lanelet_map(make_scenario("train"), tmp_path / "train.osm"))
    env = RoundaboutInsertionEnv(config={"task": {"scenario": osm, "level": "high"}})
    env.reset(seed=4)
    clone = env.snapshot()
    actions = np.random.default_rng(4).integers(0, 3, 5000)
    assert _same(_steps(clone, actions), _steps(env, actions))
    oracle = make_policy("oracle", env)
    env.reset(seed=5)
    done = False
    while not done:
        _, _, done, _, info = env.step(oracle.act())
    assert info["outcome"] != "crash"


def test_the_oracle_plans_again_when_another_driver_overrides_it():
    """As DAgger's teacher the oracle labels states a student reaches: a committed plan the student did not
    follow is no longer the future, so the oracle looks again."""
    env = RoundaboutInsertionEnv(config={"task": {"level": "low"}})
    oracle = make_policy("oracle", env)
    env.reset(seed=0)
    assert oracle.act() == 0 and oracle.last_episode.committed_plan == "go"  # an empty road: go at once
    looked = oracle.last_episode.rollouts
    env.step(1)  # the student waits instead
    oracle.act()
    assert oracle.last_episode.rollouts > looked


def test_the_oracle_labels_a_students_states_for_imitation():
    from hwround.config.schema import ImitationConfig, TrainConfig
    from hwround.training.algorithms import env_factory
    from hwround.training.imitation import collect_demonstrations

    env = env_factory(TrainConfig(name="oracle_teacher", level_mix=("high",)))()
    demos = collect_demonstrations(env, ImitationConfig(teacher="oracle", decisions=60), gamma=0.99, progress=False)
    assert len(demos) == 60 and set(np.unique(demos.action)) <= {0, 1, 2}
