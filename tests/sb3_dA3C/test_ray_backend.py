"""DA3C and A3C with ``backend="ray"`` on a local Ray instance: counts, callbacks, failures, save/load. That it
learns is measured by ``benchmarks/cartpole_budget.py`` (asynchronous learners make a convergence run a coin)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from test_da3c import CountSteps, _dying_cartpole  # the learner actors import it from tests/ too

from sb3_dA3C import A3C, DA3C

pytestmark = [pytest.mark.ray, pytest.mark.processes]

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    # The learner actors unpickle this module's env factories: they need its folder on their path.
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
    ray.init(num_cpus=2, include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield
    ray.shutdown()


def test_counts_and_callbacks():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0, backend="ray")
    counter = CountSteps()
    model.learn(2000, callback=counter, log_interval=0)
    # One update per finished episode per learner, counted by the parameter server.
    assert model.updates.tolist() == model.worker_episodes.tolist()
    assert model.updates.min() > 0
    assert counter.steps == model.num_timesteps >= 2000


def test_final_parameters_come_back_and_save_load(tmp_path):
    model = A3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0, backend="ray")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(1000, log_interval=0)
    assert all(not np.array_equal(a, b.detach()) for a, b in zip(before, model.policy.parameters()))
    assert int(model.policy.optimizer.state_dict()["state"][0]["step"]) == model.updates.sum()
    model.save(tmp_path / "m.zip")
    loaded = A3C.load(tmp_path / "m.zip", env="CartPole-v1", backend="ray")
    assert loaded.backend == "ray"
    obs = np.random.default_rng(0).normal(size=(20, 4)).astype(np.float32)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    loaded.learn(500, reset_num_timesteps=False, log_interval=0)  # the server starts from the loaded state
    assert int(loaded.policy.optimizer.state_dict()["state"][0]["step"]) == loaded.updates.sum()
    assert loaded.num_timesteps >= 1500


def _raises():
    raise OSError("no such road")


def test_failing_and_dead_learners_stop_learn():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=2, seed=0, backend="ray")
    model.env_factory = _raises
    with pytest.raises(RuntimeError, match=r"(?s)learner [01] failed.*no such road"):
        model.learn(1000)
    model.env_factory = _dying_cartpole
    with pytest.raises(RuntimeError, match=r"learner [01] \(Ray actor\) died"):
        model.learn(100_000)


def test_too_few_cpus_is_refused():
    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=3, seed=0, backend="ray")
    with pytest.raises(ValueError, match="the Ray cluster has 2 CPUs"):
        model.learn(100)
