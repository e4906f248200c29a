"""The learned passive driver: its observation and reward by hand, its numpy forward pass against SB3's, the
driver contract in the simulator, the config switch, the multi-agent training env and ``hwround train``."""

import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from hwround.cli import main
from hwround.config.schema import DriverConfig, LearnedDriverConfig, PassiveRewardConfig, ShieldConfig
from hwround.envs.passives import PassiveTrainingVecEnv
from hwround.scenarios import make_scenario
from hwround.traffic import TrafficSimulator
from hwround.traffic.drivers import make_driver
from hwround.traffic.drivers.learned import (
    FEATURE_INDEX,
    OBSERVATION_SIZE,
    Crossings,
    LearnedDriver,
    NumpyPolicy,
    crossings,
    entry_gap,
    held_motion,
    observations,
    queue_leaders,
    shield,
    step_rewards,
    terminal_reward,
)

F = FEATURE_INDEX
#: The learned driver without its shield: the policy's actions as chosen.
BARE = DriverConfig(learned=LearnedDriverConfig(shield=ShieldConfig(enabled=False)))


def constant_policy(action: int) -> NumpyPolicy:
    """A policy that always prefers ``action`` (zero weights, a bias on it)."""
    bias = np.zeros(3)
    bias[action] = 1.0
    return NumpyPolicy([(np.zeros((3, OBSERVATION_SIZE)), bias)])


@pytest.fixture
def two_cars():
    return make_two_cars()


def make_two_cars():
    """The two cars of the tests: an entrant at leg 0 (route 0 -> 1), front 10 m before its yield line at 4 m/s,
    and a circulating car (route 2 -> 1) whose front is 10 m before leg 0's conflict zone at 5 m/s (train's route
    table: the zone is 50-58.9 m along the entering route and 86.5-94.3 m along the circulating one)."""
    roundabout = make_scenario("train")
    sim = TrafficSimulator(roundabout, "high", seed=0, arrival_rates=np.zeros(roundabout.n_legs))
    entrant = roundabout.route(0, 1).index
    circulating = roundabout.route(2, 1).index
    assert sim.table.span_start[entrant, 0] == pytest.approx(50.0, abs=0.05)
    assert sim.table.span_start[circulating, 0] == pytest.approx(86.5, abs=0.05)
    a = sim.add_vehicle(entrant, 40.0 - 2.25, 4.0, length=4.5, aggressiveness=0.3, target_speed=9.0)
    b = sim.add_vehicle(
        circulating, sim.table.span_start[circulating, 0] - 10.0 - 2.25, 5.0, length=4.5, target_speed=12.0
    )
    return sim, sim.row_of(a), sim.row_of(b)


def test_the_observation_of_an_entrant_and_a_circulating_car_by_hand(two_cars):
    sim, a, b = two_cars
    cfg = LearnedDriverConfig()
    obs = observations(sim.driver_view(), cfg, longest_route=float(sim.table.length.max()))
    assert obs.shape == (2, OBSERVATION_SIZE) and obs.dtype == np.float32
    t = sim.table
    entrant = obs[a]
    assert entrant[F["on_road"]] == 1.0 and entrant[F["speed"]] == pytest.approx(4 / 15)
    assert entrant[F["target_speed"]] == pytest.approx(9 / 15) and entrant[F["aggressiveness"]] == pytest.approx(0.3)
    assert entrant[F["elapsed_ratio"]] == 0.0
    assert entrant[F["to_goal"]] == pytest.approx((t.length[0 * 3 + 1] - 40.0) / t.length.max(), rel=1e-5)
    assert entrant[F["to_yield_line"]] == pytest.approx(10 / 50, abs=2e-3)
    # Its leader is the circulating car, projected onto the lane they will share after the merge (the
    # simulator's merge look-ahead): 1 m ahead of the entrant there, so their bodies would overlap.
    assert sim.view.leader[a] == b and entrant[F["leader_speed"]] == pytest.approx(5 / 15)
    assert entrant[F["leader_gap"]] == pytest.approx(sim.view.leader_gap[a] / 50) and entrant[F["leader_gap"]] < 0
    assert entrant[F["closing_speed"]] == pytest.approx((4 - 5) / 15)
    # Its next zone is its own entry's, 10 m ahead; the circulating car reaches it in 10 m / 5 m/s = 2 s.
    assert entrant[F["to_zone"]] == pytest.approx(0.2, abs=2e-3) and entrant[F["entering_zone"]] == 1.0
    assert entrant[F["other_to_zone"]] == pytest.approx(0.2, abs=2e-3)
    assert entrant[F["other_time"]] == pytest.approx(2.0 / 10, abs=1e-3)
    assert entrant[F["other_speed"]] == pytest.approx(5 / 15)
    # The circulating car sees the same zone ahead, and the entrant 10 m from it at 4 m/s: 2.5 s.
    ring = obs[b]
    assert ring[F["to_zone"]] == pytest.approx(0.2, abs=2e-3) and ring[F["entering_zone"]] == 0.0
    assert ring[F["other_time"]] == pytest.approx(2.5 / 10, abs=1e-3) and ring[F["other_speed"]] == pytest.approx(
        4 / 15
    )
    assert ring[F["to_yield_line"]] < 0  # its own entry's line lies behind it


def test_a_stopped_crossing_car_is_seen_as_never_arriving(two_cars):
    sim, a, b = two_cars
    sim.vehicles.v[b] = 0.0
    sim.refresh_view()
    obs = observations(sim.driver_view(), LearnedDriverConfig(), longest_route=float(sim.table.length.max()))
    assert obs[a, F["other_time"]] == 1.0 and obs[a, F["other_to_zone"]] == pytest.approx(0.2, abs=2e-3)


def test_rewards_by_hand():
    r = PassiveRewardConfig()
    # 2 m driven of a 200 m longest route; 12 m/s where 10 are desired (20 % over); gap 5 m < 12 m/s * 1 s.
    got = step_rewards(np.array([2.0]), np.array([12.0]), np.array([10.0]), np.array([5.0]), np.array([0.25]), 200.0, r)
    assert got[0] == pytest.approx(1.0 * 2 / 200 - 0.02 * 0.2 - 0.01 * 0.75)
    # Within the desired speed and with room: progress only.
    got = step_rewards(np.array([2.0]), np.array([8.0]), np.array([10.0]), np.array([20.0]), np.array([0.25]), 200.0, r)
    assert got[0] == pytest.approx(0.01)
    assert terminal_reward("reach", 0.3, r) == 1.0
    assert terminal_reward("crash", 0.25, r) == pytest.approx(-(1.0 + 0.75))  # a timid driver pays more
    assert terminal_reward("crash", 1.0, r) == pytest.approx(-1.0)
    assert terminal_reward("time_over", 1.0, r) == pytest.approx(-1.0)  # an aggressive one pays more for lateness
    assert terminal_reward("time_over", 0.0, r) == pytest.approx(-0.5)
    with pytest.raises(ValueError, match="outcome 'lost'"):
        terminal_reward("lost", 0.5, r)


def test_the_numpy_forward_pass_equals_sb3s(tmp_path):
    from stable_baselines3 import PPO

    env = PassiveTrainingVecEnv("train", "low", seed=0)
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [16, 8]}, n_steps=8, batch_size=32, seed=0, device="cpu")
    obs = env.reset()
    with torch.no_grad():
        features = model.policy.extract_features(torch.as_tensor(obs), model.policy.pi_features_extractor)
        expected = model.policy.action_net(model.policy.mlp_extractor.forward_actor(features)).numpy()
    np.testing.assert_allclose(NumpyPolicy.from_sb3_policy(model.policy).logits(obs), expected, atol=1e-5)
    model.save(tmp_path / "m.zip")
    np.testing.assert_allclose(NumpyPolicy.load(tmp_path / "m.zip").logits(obs), expected, atol=1e-5)
    with pytest.raises(FileNotFoundError, match="no learned-driver model at"):
        NumpyPolicy.load(tmp_path / "missing.zip")


def test_the_driver_holds_its_chosen_acceleration_between_decisions(two_cars):
    sim, _a, _b = two_cars
    driver = LearnedDriver(BARE, policy=constant_policy(0))  # always accelerate: +1 m/s^2 (the shield off)
    sim.policy = driver
    driver.reset(sim.capacity)
    for r in range(sim.n):
        driver.spawned(r)
    v0 = sim.vehicles.v[: sim.n].copy()
    steps = 3 * sim.decision_every
    for _ in range(steps):
        sim.step()
    np.testing.assert_allclose(sim.vehicles.v[: sim.n], v0 + 1.0 * steps * sim.dt, atol=1e-9)
    assert (driver.last_action[: sim.n] == 0).all()


def test_drivers_policy_learned_selects_the_learned_driver_by_one_config_switch(tmp_path):
    from stable_baselines3 import A2C

    env = PassiveTrainingVecEnv("train", "low", seed=0)
    A2C("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu").save(tmp_path / "drivers.zip")
    cfg = DriverConfig(policy="learned", learned=LearnedDriverConfig(model=str(tmp_path / "drivers.zip")))
    assert isinstance(make_driver(cfg), LearnedDriver)
    roundabout = make_scenario("train")
    sim = TrafficSimulator(roundabout, "medium", drivers=cfg, seed=1)
    sim.run(60.0)
    assert sim.log.spawned > 0 and np.isfinite(sim.vehicles.v[: sim.n]).all()
    with pytest.raises(FileNotFoundError, match="no learned-driver model"):
        TrafficSimulator(
            roundabout, "low", drivers=DriverConfig(policy="learned", learned=LearnedDriverConfig(model="nope.zip"))
        ).run(1.0)


def test_the_training_env_gives_every_passive_a_slot_and_ends_trips_as_the_reward_says():
    env = PassiveTrainingVecEnv("train", "high", seed=5)  # a seed whose never-braking passives crash early
    assert env.num_envs == 8  # train's high level: at most 8 passives
    obs = env.reset()
    assert obs.shape == (8, OBSERVATION_SIZE) and ((obs[:, F["on_road"]] == 1.0) == (env.ids >= 0)).all()
    outcomes, returns = [], []
    for _ in range(1500):
        obs, _rewards, dones, infos = env.step(np.zeros(8, dtype=np.int64))  # never brake: crashes
        for k in np.flatnonzero(dones):
            info = infos[k]
            outcomes.append(info["outcome"])
            returns.append(info["episode"]["r"])
            assert info["terminal_observation"].shape == (OBSERVATION_SIZE,) and not info["TimeLimit.truncated"]
            assert info["is_success"] == (info["outcome"] == "reach")
    assert "crash" in outcomes and "reach" in outcomes
    # No two slots drive the same vehicle, and every vehicle on the road belongs to a slot.
    live = env.ids[env.ids >= 0]
    assert len(set(live.tolist())) == len(live) == env.sim.n
    # A reach pays the whole route's progress (<= 1) and the terminal +1, less small costs.
    assert max(returns) <= 2.0 + 1e-6


def test_a_trip_that_runs_out_of_time_ends_as_a_time_over():
    drivers = DriverConfig(learned=LearnedDriverConfig(time_budget_factor=0.1, time_budget_slack=1.0))
    env = PassiveTrainingVecEnv("train", "low", drivers=drivers, seed=0)
    env.reset()
    outcomes = []
    for _ in range(200):
        _, _rewards, dones, infos = env.step(np.full(env.num_envs, 2))  # brake: never arrive
        outcomes += [infos[k]["outcome"] for k in np.flatnonzero(dones)]
    assert outcomes and set(outcomes) == {"time_over"}


@pytest.mark.processes
def test_hwround_train_trains_the_passives_and_the_result_drives(tmp_path, capsys):
    out = tmp_path / "runs"
    assert main(["train", "--config", "passives_train", "--frames", "4000", "--out", str(out), "--no-progress"]) == 0
    run = out / "passives_train"
    meta = json.loads((run / "meta.json").read_text())
    assert meta["frames"] >= 4000 and (run / "episodes.csv").exists() and (run / "evals.csv").exists()
    cfg = DriverConfig(policy="learned", learned=LearnedDriverConfig(model=str(run / "model.zip")))
    sim = TrafficSimulator(make_scenario("train"), "high", drivers=cfg, seed=2)
    sim.run(30.0)
    assert sim.log.spawned > 0


@pytest.fixture(scope="module")
def untrained_model(tmp_path_factory):
    from stable_baselines3 import A2C

    path = tmp_path_factory.mktemp("drivers") / "drivers.zip"
    env = PassiveTrainingVecEnv("train", "low", seed=0)
    A2C("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu").save(path)
    return path


def test_the_active_meets_learned_passives_by_one_switch_in_evaluate_and_render(untrained_model, tmp_path, capsys):
    from hwround.envs import RoundaboutInsertionEnv
    from hwround.traffic.drivers.learned import passives_task

    env = RoundaboutInsertionEnv(config={"task": {"level": "low", **passives_task(str(untrained_model))}})
    env.reset(seed=0)
    assert isinstance(env.sim.policy, LearnedDriver)
    args = ["--policy", "gap:3", "--episodes", "2", "--levels", "low", "--out", str(tmp_path)]
    assert main(["evaluate", *args, "--passives", str(untrained_model), "--name", "learned"]) == 0
    assert json.loads((tmp_path / "learned.json").read_text())["passives"] == str(untrained_model)
    assert not (tmp_path / "learned.partial.jsonl").exists()  # the checkpoint goes once the results are written
    assert (
        main(
            [
                "render",
                "--policy",
                "gap:3",
                "--level",
                "low",
                "--passives",
                str(untrained_model),
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert list(tmp_path.glob("*.mp4"))
    with pytest.raises(SystemExit):
        main(["evaluate", "--policy", "gap:3", "--passives", "missing.zip"])
    assert (
        "'missing.zip' is not allowed; allowed: rule, or a learned-driver model (an existing .zip, or a shipped one: "
        in capsys.readouterr().err
    )


def test_the_shield_options_of_learned_passives_by_set_in_evaluate(untrained_model, tmp_path, capsys):
    from hwround.envs import RoundaboutInsertionEnv
    from hwround.traffic.drivers.learned import passives_task

    protocol = {"gap": 3.0, "aggressive_gap": 1.5, "yield_to_entrants": True}
    env = RoundaboutInsertionEnv(config={"task": {"level": "low", **passives_task(str(untrained_model), protocol)}})
    env.reset(seed=0)
    shield_config = env.sim.policy.learned.shield
    assert (shield_config.gap, shield_config.aggressive_gap, shield_config.yield_to_entrants) == (3.0, 1.5, True)
    args = ["--policy", "gap:3", "--episodes", "2", "--levels", "low", "--out", str(tmp_path)]
    shield = "task.drivers.learned.shield."
    options = ["--set", f"{shield}gap=3", f"{shield}aggressive_gap=1.5", f"{shield}yield_to_entrants=true"]
    assert main(["evaluate", *args, "--name", "p", "--passives", str(untrained_model), *options]) == 0
    written = json.loads((tmp_path / "p.json").read_text())
    assert written["set"] == options[1:]
    # The flag it replaced is gone: a report's older command names the version that made it.
    with pytest.raises(SystemExit):
        main(["evaluate", *args, "--name", "q", "--passives", str(untrained_model), "--passives-shield", "gap=3"])
    capsys.readouterr()
    # Without a model, and with a key or value the schema does not allow: errors that name them.
    assert main(["evaluate", *args, *options]) == 2
    expected = f"{shield}gap, {shield}aggressive_gap, {shield}yield_to_entrants set options of learned passives, "
    assert expected in capsys.readouterr().err
    for bad, message in (
        (f"{shield}gap=30", f"{shield}gap=30: 'drivers.learned.shield.gap' = 30.0 is not allowed; allowed: a number"),
        (f"{shield}yield=1", "allowed: one of the keys enabled, gap, aggressive_gap, yield_to_entrants"),
    ):
        with pytest.raises(SystemExit):
            main(["evaluate", *args, "--passives", str(untrained_model), "--set", bad])
        assert message in capsys.readouterr().err


def test_a_conflict_is_resolved_by_who_reaches_the_zone_first():
    from hwround.traffic.metrics import Conflict, track_conflicts

    roundabout = make_scenario("train")
    sim = TrafficSimulator(roundabout, "high", seed=0, arrival_rates=np.zeros(roundabout.n_legs))
    # A timid entrant stopped 1 m before its yield line, an aggressive circulating car (no courtesy) 10 m before
    # that leg's zone at 8 m/s: the rule-based entrant waits for it (2.2 s to the merge point is below any
    # critical gap).
    sim.add_vehicle(roundabout.route(0, 1).index, 49.0 - 2.25, 0.0, length=4.5, aggressiveness=0.1)
    circulating = roundabout.route(2, 1).index
    sim.add_vehicle(circulating, sim.table.span_start[circulating, 0] - 12.25, 8.0, length=4.5, aggressiveness=1.0)
    conflicts = track_conflicts(sim, 8.0)
    assert conflicts == [Conflict(0, 0.1, 1.0, entrant_first=False)]
    assert conflicts[0].timid_yielded is True
    assert Conflict(0, 0.2, 0.7, entrant_first=True).timid_yielded is False
    assert Conflict(0, 0.5, 0.5, entrant_first=True).timid_yielded is None


def test_collisions_count_once_per_pair_of_vehicles():
    from hwround.traffic.metrics import passive_collisions
    from hwround.traffic.simulator import TrafficLog

    log = TrafficLog(collisions=[(1.0, 3, 4, True), (1.1, 4, 3, True), (1.2, 3, 4, True), (2.0, 5, 9, False)])
    assert passive_collisions(log) == [(1.0, 3, 4, True)]  # the active's collision (not passive) is not counted


def test_the_cut_in_cost_falls_on_an_entrant_inside_its_zone_with_a_circulating_car_due(two_cars):
    from hwround.traffic.drivers.learned import cutting_in

    sim, a, _b = two_cars
    cfg = LearnedDriverConfig(reward=PassiveRewardConfig(cut_in=0.05))
    longest = float(sim.table.length.max())
    # 10 m before its line: not cutting in yet.
    assert not cutting_in(observations(sim.driver_view(), cfg, longest), cfg).any()
    sim.vehicles.s[a] += 12.0  # its front 2 m into the zone; the circulating car due in 2 s (< 3 s)
    sim.refresh_view()
    assert cutting_in(observations(sim.driver_view(), cfg, longest), cfg).tolist() == [a == 0, a == 1]
    r = cfg.reward
    got = step_rewards(
        np.array([0.0]),
        np.array([5.0]),
        np.array([10.0]),
        np.array([50.0]),
        np.array([0.2]),
        200.0,
        r,
        np.array([True]),
    )
    assert got[0] == pytest.approx(-0.8 * 0.05)  # weighed by timidity, 1 - 0.2


def test_a_model_with_another_number_of_actions_is_refused_by_name():
    cfg = DriverConfig(learned=LearnedDriverConfig(accelerations=(1.0, 0.0, -2.0, -4.0)))
    with pytest.raises(
        ValueError, match=r"chooses among 3 actions; drivers.learned.accelerations = \[1.0, 0.0, -2.0, -4.0\] has 4"
    ):
        LearnedDriver(cfg, policy=constant_policy(0))


def test_a_models_actions_come_from_its_run_config(tmp_path, untrained_model):
    import shutil

    import yaml

    from hwround.traffic.drivers.learned import learned_drivers

    run = tmp_path / "run"
    run.mkdir()
    shutil.copyfile(untrained_model, run / "model.zip")
    (run / "config.yaml").write_text(yaml.safe_dump({"task": {"drivers": {"learned": {"accelerations": [1, 0, -3]}}}}))
    assert learned_drivers(run / "model.zip").learned.accelerations == (1.0, 0.0, -3.0)
    assert learned_drivers(untrained_model).learned.accelerations == LearnedDriverConfig().accelerations  # no card


# ------------------------------------------------------------------------------------------------ the shield

ACCELERATIONS = np.array([1.0, 0.0, -2.0])  # accelerate, keep, brake: indices 0, 1, 2


def shield_obs(
    speed,
    leader_gap=None,
    leader_speed=0.0,
    to_line=-10.0,
    entering=0.0,
    committed=1.0,
    other_time=None,
    aggressiveness=0.0,
):
    """One observation row with the features the shield reads, in metres, m/s and s (scaled as the driver's)."""
    cfg = LearnedDriverConfig()
    obs = np.zeros((1, OBSERVATION_SIZE), dtype=np.float32)
    obs[0, F["speed"]] = speed / cfg.speed_scale
    obs[0, F["aggressiveness"]] = aggressiveness
    obs[0, F["leader_gap"]] = 1.0 if leader_gap is None else leader_gap / cfg.horizon
    obs[0, F["leader_speed"]] = leader_speed / cfg.speed_scale
    obs[0, F["to_yield_line"]] = to_line / cfg.horizon
    obs[0, F["entering_zone"]] = entering
    obs[0, F["committed"]] = committed
    obs[0, F["other_time"]] = 1.0 if other_time is None else other_time / cfg.time_scale
    return obs


def shielded(obs, action, config=None, **kw):
    return int(shield(obs, np.array([action]), ACCELERATIONS, config or LearnedDriverConfig(), 0.2, **kw)[0])


def test_held_motion_by_hand():
    v, d = held_motion(np.array([4.0, 0.2, 3.0]), np.array([-2.0, -2.0, 1.0]), 0.2)
    # 4 - 2 * 0.2 = 3.6, 4 * 0.2 - 0.04 = 0.76; 0.2 m/s stops after 0.1 s: 0.2^2 / 4 = 0.01; 3.2, 0.6 + 0.02.
    np.testing.assert_allclose(v, [3.6, 0.0, 3.2], atol=1e-6)
    np.testing.assert_allclose(d, [0.76, 0.01, 0.62], atol=1e-6)


def test_the_shield_keeps_room_behind_the_leader_by_hand():
    # 10 m/s towards a stopped leader; the stop after each action held 0.2 s at -2 m/s^2 (margin 1 m):
    # accelerate 2.02 + 10.2^2 / 4 = 28.03 m, keep 2 + 25 = 27 m, brake 1.96 + 9.6^2 / 4 = 25 m.
    assert shielded(shield_obs(10.0, leader_gap=30.0), 0) == 0  # 28.03 <= 29: safe as chosen
    assert shielded(shield_obs(10.0, leader_gap=28.5), 0) == 1  # 28.03 > 27.5 >= 27: keep
    assert shielded(shield_obs(10.0, leader_gap=26.5), 0) == 2  # only the brake (25 <= 25.5)
    assert shielded(shield_obs(10.0, leader_gap=20.0), 1) == 2  # nothing is safe: the strongest brake
    # A leader at 10 m/s stops in 25 m too: 20 + 25 - 28.03 >= 1.
    assert shielded(shield_obs(10.0, leader_gap=20.0, leader_speed=10.0), 0) == 0
    # A chosen brake is never replaced by anything stronger than itself, nor raised.
    assert shielded(shield_obs(10.0, leader_gap=5.0), 2) == 2
    # The queue leader counts as a leader too (here: stopped 20 m ahead where the observed leader is far).
    assert shielded(shield_obs(10.0), 0, queue_gap=np.array([20.0]), queue_speed=np.array([0.0])) == 2
    assert shielded(shield_obs(10.0), 0, queue_gap=np.array([np.inf]), queue_speed=np.array([0.0])) == 0


def test_the_shield_stops_an_entrant_at_its_line_only_while_a_crossing_vehicle_is_due_by_hand():
    entrant = {"entering": 1.0, "committed": 0.0}
    # 8 m/s, 18 m before the line, a crossing vehicle due in 3 s (< 4.5 + 18 / 8): the room is 17 m;
    # keep needs 1.6 + 16 = 17.6 m, brake 1.56 + 7.6^2 / 4 = 16 m.
    assert shielded(shield_obs(8.0, to_line=18.0, other_time=3.0, **entrant), 1) == 2
    # 20 m before it: keep (17.6) and accelerate (1.62 + 8.2^2 / 4 = 18.43) fit in 19 m.
    assert shielded(shield_obs(8.0, to_line=20.0, other_time=3.0, **entrant), 0) == 0
    # Due only in 8 s (> 4.5 + 18 / 8 = 6.75 s): no yield check.
    assert shielded(shield_obs(8.0, to_line=18.0, other_time=8.0, **entrant), 1) == 1
    # 10 m before the line nothing stops it: going on beats stopping in the zone, the check is dropped.
    assert shielded(shield_obs(8.0, to_line=10.0, other_time=3.0, **entrant), 0) == 0
    # Stopped at the line: it may keep (stay), not accelerate.
    assert shielded(shield_obs(0.0, to_line=0.5, other_time=3.0, **entrant), 0) == 1
    # A committed vehicle (entering for everyone) and a circulating one are not stopped at any line.
    assert shielded(shield_obs(8.0, to_line=18.0, other_time=3.0, entering=1.0, committed=1.0), 1) == 1
    assert shielded(shield_obs(8.0, to_line=18.0, other_time=3.0, entering=0.0, committed=0.0), 1) == 1


def test_entry_gaps_shrink_with_aggressiveness_by_hand():
    graded = ShieldConfig(gap=4.5, aggressive_gap=3.0)
    # 4.5 + (3 - 4.5) a, a clipped to [0, 1].
    np.testing.assert_allclose(entry_gap(np.array([0.0, 0.5, 1.0, 1.4, -0.2]), graded), [4.5, 3.75, 3.0, 3.0, 4.5])
    np.testing.assert_allclose(entry_gap(np.array([0.0, 1.0]), ShieldConfig(gap=4.5)), [4.5, 4.5])
    # Stopped at its line (reach 0.5 / 1 m/s = 0.5 s), a crossing vehicle due in 4 s: a timid entrant waits
    # (4 < 4.5 + 0.5), an aggressive one goes (4 >= 3 + 0.5).
    config = LearnedDriverConfig(shield=graded)
    stopped = {"to_line": 0.5, "other_time": 4.0, "entering": 1.0, "committed": 0.0}
    assert shielded(shield_obs(0.0, aggressiveness=0.0, **stopped), 0, config) == 1
    assert shielded(shield_obs(0.0, aggressiveness=1.0, **stopped), 0, config) == 0


def protocol_rows(circulating_to_zone: float, entrant_to_line: float):
    """An entrant stopped near or past leg 0's yield line (row 0) and a circulating car at 10 m/s whose next zone
    is leg 1's, 5 m ahead, and leg 0's ``circulating_to_zone`` m ahead (row 1); no crossing vehicle is due."""
    entrant = shield_obs(0.0, to_line=entrant_to_line, entering=1.0, committed=0.0)
    circulating = shield_obs(10.0)
    crossing = Crossings(
        zone_leg=np.array([0, 1]),
        to_zone=np.array([[max(entrant_to_line, 0.0), np.inf], [circulating_to_zone, 5.0]]),
        entering=np.array([[True, False], [False, False]]),
        unstoppable=np.array([False, False]),
    )
    return np.vstack([entrant, circulating]), crossing


def test_the_crossing_protocol_keeps_circulating_cars_able_to_stop_before_a_crossed_zone_by_hand():
    def chosen(to_zone, to_line=-1.0):
        obs, crossing = protocol_rows(to_zone, to_line)
        return shield(obs, np.array([0, 0]), ACCELERATIONS, LearnedDriverConfig(), 0.2, crossing=crossing).tolist()

    # The entrant is past its line; leg 0's zone is the circulating car's second. Stops after 0.2 s (margin 1 m):
    # accelerate 28.03 m, keep 27 m, brake 25 m (as the leader test).
    assert chosen(30.0) == [0, 0]  # 28.03 <= 29
    assert chosen(28.5) == [0, 1]  # keep: 27 <= 27.5
    assert chosen(26.5) == [0, 2]  # brake: 25 <= 25.5
    assert chosen(20.0) == [0, 0]  # too close to stop: it goes on
    # The entrant waits 0.5 m before its line and can stop there: nobody crosses, nobody yields.
    obs, crossing = protocol_rows(26.5, 0.5)
    obs[0, F["other_time"]] = 0.1  # a crossing vehicle due now holds it
    assert shield(obs, np.array([0, 0]), ACCELERATIONS, LearnedDriverConfig(), 0.2, crossing=crossing).tolist() == [
        1,
        0,
    ]
    # An entrant whose crossing vehicle could no longer stop waits, however late that vehicle is due.
    entrant = shield_obs(0.0, to_line=0.5, entering=1.0, committed=0.0)
    held = Crossings(np.array([0]), np.array([[0.5]]), np.array([[True]]), unstoppable=np.array([True]))
    assert shielded(entrant, 0, crossing=held) == 1
    assert shielded(entrant, 0, crossing=replace(held, unstoppable=np.array([False]))) == 0


def test_crossings_of_the_two_cars_by_hand(two_cars):
    sim, a, b = two_cars
    # The circulating car is 10 m before leg 0's zone at 5 m/s: it stops in 25 / 4 = 6.25 m (brake 2 m/s^2),
    # 10 - 6.25 >= 1 m; 5 m before it, 5 - 6.25 < 1 m: it no longer can.
    found = crossings(sim.driver_view(), brake=2.0, margin=1.0)
    assert found.zone_leg[a] == 0 and found.zone_leg[b] == 0
    assert found.to_zone[a, 0] == pytest.approx(10.0, abs=0.05) and found.to_zone[b, 0] == pytest.approx(10.0)
    assert found.entering[a, 0] and not found.entering[b, 0]
    assert not found.unstoppable.any()
    sim.vehicles.s[b] += 5.0
    sim.refresh_view()
    closer = crossings(sim.driver_view(), brake=2.0, margin=1.0)
    assert closer.unstoppable[a] and not closer.unstoppable[b]  # only entrants are held by it


def protocol_run(yield_to_entrants: bool):
    """An aggressive entrant stopped 1 m before leg 0's line takes a 4.5 s gap (its gap: 3 s + 1 s to its line)
    to a circulating car 45 m before the zone at 10 m/s; both are told to accelerate throughout. Returns when the
    entrant's rear left the zone, when the circulating car's front reached it, the collisions logged."""
    roundabout = make_scenario("train")
    sim = TrafficSimulator(roundabout, "high", seed=0, arrival_rates=np.zeros(roundabout.n_legs))
    t = sim.table
    enter, ring = roundabout.route(0, 1).index, roundabout.route(2, 1).index
    e = sim.add_vehicle(enter, t.stop_s[enter] - 1.0 - 2.25, 0.0, length=4.5, aggressiveness=1.0, target_speed=9.0)
    c = sim.add_vehicle(ring, t.span_start[ring, 0] - 45.0 - 2.25, 10.0, length=4.5, target_speed=12.0)
    checks = ShieldConfig(aggressive_gap=3.0, yield_to_entrants=yield_to_entrants)
    driver = LearnedDriver(DriverConfig(learned=LearnedDriverConfig(shield=checks)), policy=constant_policy(0))
    sim.policy = driver
    driver.reset(sim.capacity)
    for r in range(sim.n):
        driver.spawned(r)
    left = reached = None
    for _ in range(int(10.0 / sim.dt)):
        sim.step()
        re, rc = sim.find_row(e), sim.find_row(c)
        if left is None and re is not None and sim.view.front[re] - 4.5 > t.span_end[enter, 0]:
            left = sim.time
        if reached is None and rc is not None and sim.view.front[rc] > t.span_start[ring, 0]:
            reached = sim.time
    return left, reached, len(sim.log.collisions)


def test_with_the_crossing_protocol_the_circulating_car_yields_to_an_entrant_that_took_a_short_gap():
    left, reached, collisions = protocol_run(yield_to_entrants=True)
    assert left is not None and reached is not None and reached > left and collisions == 0
    # Without it the entrant's 1 m/s^2 is too slow for the gap it took: the circulating car runs into it.
    left, reached, collisions = protocol_run(yield_to_entrants=False)
    assert reached < left and collisions > 0


def test_queue_leaders_are_the_next_unmerged_vehicle_of_the_same_approach(two_cars):
    sim, a, b = two_cars
    behind = sim.row_of(sim.add_vehicle(sim.vehicles.route[a], 20.0, 6.0, length=4.5))
    sim.refresh_view()
    gap, speed = queue_leaders(sim.driver_view())
    # The entrant's centre is at 37.75 m, the new one's at 20 m: 17.75 - 4.5 = 13.25 m, the leader at 4 m/s.
    assert gap[behind] == pytest.approx(13.25) and speed[behind] == pytest.approx(4.0)
    assert np.isinf(gap[a]) and np.isinf(gap[b])  # nobody ahead on their approaches


def test_the_shield_holds_the_entrant_at_its_line_until_the_circulating_car_has_passed(two_cars):
    # The two cars: the circulating one is due at leg 0's zone in 2 s; the entrant, 10 m before its line at
    # 4 m/s, is told to accelerate throughout. Shielded, it crosses its line only after the circulating car has
    # left the zone, and then goes on.
    sim, a, b = two_cars
    driver = LearnedDriver(DriverConfig(), policy=constant_policy(0))
    sim.policy = driver
    driver.reset(sim.capacity)
    for r in range(sim.n):
        driver.spawned(r)
    driver.overridden[sim.n :] = True  # stale rows beyond the live ones (vehicles gone) are not counted
    entrant, circulating = int(sim.vehicles.id[a]), int(sim.vehicles.id[b])
    line = sim.table.stop_s[sim.vehicles.route[a]]
    zone_end = sim.table.span_end[sim.vehicles.route[b], 0]
    crossed_at = passed_at = None
    for _ in range(int(8.0 / sim.dt)):
        sim.step()
        row, other = sim.find_row(entrant), sim.find_row(circulating)
        if passed_at is None and sim.view.front[other] - sim.vehicles.length[other] > zone_end:
            passed_at = sim.time
        if crossed_at is None and sim.view.front[row] > line:
            crossed_at = sim.time
    assert passed_at is not None and crossed_at is not None and crossed_at > passed_at
    assert driver.overrides > 0 and driver.decisions > driver.overrides
    assert (driver.chosen[: sim.n] == 0).all()  # the policy's choice is kept beside the action driven
    # Bare, the same policy crosses first.
    sim2, a2, _ = make_two_cars()
    bare = LearnedDriver(BARE, policy=constant_policy(0))
    sim2.policy = bare
    bare.reset(sim2.capacity)
    for r in range(sim2.n):
        bare.spawned(r)
    sim2.run(2.0)
    assert sim2.view.front[sim2.row_of(int(sim2.vehicles.id[a2]))] > line


def test_new_vehicles_of_the_learned_driver_enter_at_speeds_it_can_stop_from():
    roundabout = make_scenario("train")
    sim = TrafficSimulator(
        roundabout, "high", DriverConfig(policy="learned"), seed=0, arrival_rates=np.zeros(roundabout.n_legs)
    )
    assert sim.policy.braking == 2.0
    first = sim.row_of(sim.add_vehicle(roundabout.route(0, 1).index, 12.0, 0.0, length=4.5))
    new = sim.spawn_at(0)
    row = sim.row_of(new)
    space = sim.vehicles.s[first] - 2.25 - sim.vehicles.length[row]
    min_gap = sim.vehicles.min_gap[row]
    # At most the speed that stops in the free space at 2 m/s^2 after one decision period (0.2 s) at that
    # speed: v T + v^2 / 4 <= room (the rule-based style would allow more).
    v = sim.vehicles.v[row]
    assert v > 0.0 and v * 0.2 + v * v / 4.0 <= space - min_gap + 1e-9


def test_new_vehicles_of_the_learned_driver_can_stop_before_their_yield_line():
    roundabout = make_scenario("train")
    sim = TrafficSimulator(
        roundabout, "high", DriverConfig(policy="learned"), seed=0, arrival_rates=np.zeros(roundabout.n_legs)
    )
    speeds = []
    for _ in range(20):  # an empty approach: only the yield line limits the speed, or the style's target
        row = sim.row_of(sim.spawn_at(0))
        veh = sim.vehicles
        room = sim.table.stop_s[veh.route[row]] - veh.length[row] - veh.min_gap[row]
        v = veh.v[row]
        assert v * 0.2 + v * v / 4.0 <= room + 1e-9
        assert v == pytest.approx(min(veh.target_speed[row], -0.4 + np.sqrt(0.16 + 4.0 * room)))
        speeds.append(v)
        sim.remove_vehicle(int(veh.id[row]))
    assert min(speeds) < max(speeds)  # drawn styles: both limits occur


def test_a_level_mix_caps_the_passives_on_the_road_by_the_level_drawn():
    env = PassiveTrainingVecEnv("train", ["low", "high"], seed=0, level_period=5.0)
    assert env.num_envs == 8  # the largest level's slots
    env.reset()
    seen, before = {}, set(env.ids[env.ids >= 0].tolist())
    for _ in range(400):  # 80 simulated s: 16 draws
        obs = env.step(np.ones(8, dtype=np.int64))[0]
        now = set(env.ids[env.ids >= 0].tolist())
        if now - before:  # new vehicles only up to the level's maximum (after a drop, trips on the road end)
            assert len(now) <= {"low": 4, "high": 8}[env.level]
        assert (obs[:, F["on_road"]] == 1.0).sum() == len(now)
        seen[env.level] = max(seen.get(env.level, 0), len(now))
        before = now
    assert set(seen) == {"low", "high"} and seen["high"] > 4
    with pytest.raises(ValueError, match="traffic level 'rush' is not one of"):
        PassiveTrainingVecEnv("train", ["low", "rush"])


def test_the_shipped_shielded_passives_do_not_collide():
    # Two 25-minute runs in which, before new vehicles could always stop before their yield line, an entrant
    # spawned too fast crashed (at 1,345 s and 1,399 s); benchmarks/soak.py --passives runs all 1,020 minutes.
    from hwround.traffic.drivers.learned import learned_drivers
    from hwround.traffic.metrics import soak_run

    drivers = learned_drivers(LearnedDriverConfig().model)
    for job in (("train", "medium", 1, 1500.0), ("train", "high", 1, 1500.0)):
        result = soak_run(job, drivers=drivers)
        assert result.finished > 300 and result.collisions == [] and result.deadlocks == []
        assert 0.0 < result.overridden < 0.2  # the shield works, and the policy still drives


def test_the_benchmarks_traffic_options_reach_the_shield_and_their_made_by_line_replays_them(monkeypatch, capsys):
    import argparse

    from benchmarks.report import command_line
    from hwround.cli.options import add_traffic_options, learned_drivers
    from hwround.config.shipped import resolve_model
    from hwround.traffic.drivers.learned import shield_label

    model = str(resolve_model(LearnedDriverConfig().model))
    parser = argparse.ArgumentParser()
    add_traffic_options(parser, "a model")
    parser.add_argument("--scenarios", nargs="+", default=["train"])
    shield = "task.drivers.learned.shield."
    argv = ["--passives", model, "--set", f"{shield}gap=3", f"{shield}aggressive_gap=1.5"]
    argv += [f"{shield}yield_to_entrants=true"]
    args = parser.parse_args(argv)
    shield_config = learned_drivers(args).learned.shield
    assert (shield_config.gap, shield_config.aggressive_gap, shield_config.yield_to_entrants) == (3.0, 1.5, True)
    label = shield_label(learned_drivers(args))
    assert label == ", shielded (gap 3 s timid .. 1.5 s aggressive, circulating yield to crossing entrants)"
    assert learned_drivers(parser.parse_args([])) is None
    bare = parser.parse_args(["--passives", model, "--set", f"{shield}enabled=false"])
    assert shield_label(learned_drivers(bare)) == ", bare policy"
    # The Made-by line parses back to the same options.
    for given in (argv, ["--passives", model, "--set", f"{shield}enabled=false", "--scenarios", "a", "b"]):
        args = parser.parse_args(given)
        line = command_line("traffic.py", args)
        assert line.startswith("python -m benchmarks.traffic --passives ")
        assert parser.parse_args(line.split()[3:]) == args
    with pytest.raises(SystemExit, match="set options of learned passives, but the passives are 'rule'"):
        learned_drivers(parser.parse_args(["--set", f"{shield}gap=3"]))
