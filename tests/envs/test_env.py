"""The insertion env: spaces, observation geometry with hand-placed vehicles, actions, outcomes, reward terms,
noise, several actives, baselines and the evaluation protocol."""

import json

import gymnasium as gym
import numpy as np
import pytest
from conftest import quiet
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from hwround.baselines import ConflictRulePolicy, CriticalGapPolicy, RuleBasedPolicy, make_policy
from hwround.config.schema import PerceptionNoiseConfig
from hwround.envs import ENV_IDS, MultiActiveVecEnv, RoundaboutInsertionEnv
from hwround.task.actions import OutputState
from hwround.task.observation import layers_to_rgb, perceive

P, NP, C = int(OutputState.PERMITTED), int(OutputState.NOT_PERMITTED), int(OutputState.CAUTION)


def make_env(**task):
    return RoundaboutInsertionEnv(config={"task": {"scenario": "train", **task}})


def place_active(env, distance_to_stop, speed=0.0):
    sim, active = env.sim, env.actives[0]
    row = env.row(active)
    sim.vehicles.s[row] = sim.table.stop_s[active.route] - distance_to_stop - sim.vehicles.length[row] / 2
    sim.vehicles.v[row] = speed
    sim.refresh_view()
    return row


@pytest.fixture
def env():
    e = make_env()
    e.reset(seed=0, options={"entry": 0, "exit": 1, "aggressiveness": 0.25, "target_speed": 10.0})
    quiet(e)
    return e


@pytest.mark.parametrize("env_id", list(ENV_IDS.values()))
def test_checkers_pass_on_every_id(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)


def test_spaces_and_vector(env):
    obs, _info = env.reset(seed=3, options={"aggressiveness": -1.0, "target_speed": 9.0})
    assert obs["image"].shape == (16, 84, 84) and obs["image"].dtype == np.uint8
    assert obs["vector"].dtype == np.float32
    assert obs["vector"][1] == pytest.approx(9.0 / 15.0) and obs["vector"][2] == pytest.approx(-1.0)
    assert obs["vector"][3:].sum() == 0.0  # no action yet
    obs, *_ = env.step(C)
    assert obs["vector"][3:].tolist() == [0.0, 0.0, 1.0]


def test_observation_geometry_with_hand_placed_vehicles(env):
    sim, active = env.sim, env.actives[0]
    row = place_active(env, 20.0)
    route = sim.vehicles.route[row]
    # A passive 10 m ahead on the same approach, and one on the exit lane beside the active.
    ahead = sim.add_vehicle(int(route), float(sim.vehicles.s[row] + 10.0), 0.0, length=4.0, width=1.8, external=True)
    exit_route = env.roundabout.route(1, 0)
    exit_s = exit_route.length - (exit_route.length - exit_route.diverge_s) * 0.5
    beside = sim.add_vehicle(exit_route.index, exit_s, 0.0, length=4.0, width=1.8, external=True)
    frame = env._frame(active)
    nav, path, obstacles, stop = frame
    c = (84 - 1) / 2
    px = 50.0 / 84
    rc = int(round(c))
    assert obstacles[rc, rc] == 255  # the active itself, at the centre
    assert obstacles[int(round(c - 10.0 / px)), rc] == 255  # 10 m ahead: up the image
    assert obstacles[int(round(c + 10.0 / px)), rc] == 0  # nothing behind
    assert path[rc, rc] == 255 and path[int(round(c - 8.0 / px)), rc] == 255
    assert nav[rc, rc] == 255 and nav[2, 2] == 0  # the corner of the view is off the road
    # The stop line is 20 m ahead of the active's front: (20 + 2.25) m from its centre.
    stop_row = int(round(c - 22.25 / px))
    assert stop[stop_row - 1 : stop_row + 2, rc].max() == 255 and stop[rc, rc] == 0
    # The oncoming exit lane is on the active's left (right-hand traffic): left half of the image only.
    _rows, cols = np.nonzero(obstacles)
    beside_row = sim.row_of(beside)
    d = sim.view.xy[beside_row] - sim.view.xy[row]
    assert np.hypot(*d) < 30.0
    left_pixels = cols < c - 2
    assert left_pixels.any() and not (cols > c + 2).any()
    # The vehicle ahead is the block of obstacle pixels 10 m up the image (its own id, not the active's).
    assert sim.view.xy[sim.row_of(ahead)] == pytest.approx(sim.view.xy[row] + 10.0 * sim.view.cos_sin[row], abs=0.05)


def test_layers_side_by_side(env):
    img = layers_to_rgb(env._frame(env.actives[0]))
    assert img.shape == (84, 4 * 84, 3)


def test_permitted_accelerates_and_not_permitted_stops_at_the_line(env):
    sim, active = env.sim, env.actives[0]
    place_active(env, 30.0, speed=0.0)
    env.step(P)
    assert sim.vehicles.v[env.row(active)] == pytest.approx(2.0 * 0.2)  # a_max for one 0.2 s decision
    # 8 m/s, 20 m before the line: d_stop_line = 64 / 40 = 1.6 m/s^2 < d_max, a stop at the line in 5 s.
    place_active(env, 20.0, speed=8.0)
    env.step(NP)
    assert sim.vehicles.v[env.row(active)] == pytest.approx(8.0 - 1.6 * 0.2, abs=0.02)
    for _ in range(30):
        env.step(NP)
    row = env.row(active)
    gap = sim.table.stop_s[active.route] - sim.view.front[row]
    assert sim.vehicles.v[row] < 0.3 and -0.05 < gap < 0.5


def test_caution_holds_half_the_target_speed(env):
    sim, active = env.sim, env.actives[0]
    place_active(env, 40.0, speed=0.0)
    speeds = []
    for _ in range(40):
        env.step(C)
        speeds.append(float(sim.vehicles.v[env.row(active)]))
    assert max(speeds) <= 10.0 / 2 + 0.5 + 0.3  # target/2 + h, plus one step of a_max/2
    assert speeds[-1] > 4.0


def test_reach_outcome_and_terms(env):
    terms_seen = set()
    while True:
        _obs, reward, terminated, truncated, info = env.step(P)
        terms_seen |= set(info)
        if terminated or truncated:
            break
    assert info["outcome"] == "reach" and info["is_success"] and terminated and not truncated
    assert info["r_terminal"] == 1.0
    assert {"r_danger", "r_terminal", "r_indecision", "r_speed", "d_s", "c_f"} <= terms_seen
    assert reward == pytest.approx(info["r_danger"] + info["r_terminal"] + info["r_indecision"] + info["r_speed"])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(P)


def test_time_over_outcome():
    env = make_env(time_limit=6.0)
    env.reset(seed=1, options={"entry": 0, "exit": 1})
    quiet(env)
    steps = 0
    while True:
        *_, terminated, truncated, info = env.step(NP)
        steps += 1
        if terminated or truncated:
            break
    # The paper's available time is part of the task: a time-over is terminal (r_terminal = -1, no bootstrap).
    assert info["outcome"] == "time_over" and terminated and not truncated and info["is_success"] is False
    assert steps == 30 and info["r_terminal"] == -1.0


def test_crash_outcome_modulated_by_aggressiveness(env):
    sim, active = env.sim, env.actives[0]
    row = place_active(env, 5.0, speed=5.0)
    sim.add_vehicle(int(sim.vehicles.route[row]), float(sim.table.merge_s[active.route] + 3.0), 0.0, external=True)
    while True:
        *_, terminated, truncated, info = env.step(P)
        if terminated or truncated:
            break
    assert info["outcome"] == "crash" and terminated
    assert info["r_terminal"] == pytest.approx(-0.2 - 1.8 * (1 - 0.25))


def test_indecision_and_safety_terms(env):
    sim, active = env.sim, env.actives[0]
    row = place_active(env, 30.0, speed=8.0)
    sim.add_vehicle(
        int(sim.vehicles.route[row]), float(sim.vehicles.s[row] + 10.0), 8.0, external=True
    )  # 5.5 m gap < 8 m
    _, _, _, _, info = env.step(P)
    assert info["r_indecision"] == 0.0 and info["d_s"] is True
    assert info["r_danger"] == pytest.approx(-0.002 * 0.75)
    _, _, _, _, info = env.step(NP)
    assert info["r_indecision"] == -0.15
    assert info["r_speed"] == pytest.approx(0.0045 * sim.vehicles.v[env.row(active)] / 10.0)


def test_same_seed_same_episode():
    def run(seed):
        env = make_env()
        obs, _ = env.reset(seed=seed)
        out = [obs["image"].copy()]
        for k in range(15):
            obs, r, term, trunc, _ = env.step(k % 3)
            out.append(obs["image"].copy())
            out.append(np.array([r]))
            if term or trunc:
                break
        return out

    a, b = run(4), run(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_perception_noise_has_its_sigma_and_zero_is_exact():
    rng = np.random.default_rng(0)
    boxes = np.tile([10.0, 5.0, 0.3, 4.5, 1.8], (4000, 1))
    zero = PerceptionNoiseConfig(enabled=True, position_sigma=0.0, size_sigma=0.0, heading_sigma=0.0)
    np.testing.assert_array_equal(perceive(boxes, 0, zero, rng), boxes)
    cfg = PerceptionNoiseConfig(enabled=True, position_sigma=0.5, size_sigma=0.2, heading_sigma=0.1)
    seen = perceive(boxes, 0, cfg, rng)
    np.testing.assert_array_equal(seen[0], boxes[0])  # the active's own box is never noised
    err = seen[1:] - boxes[1:]
    assert err[:, 0].std() == pytest.approx(0.5, rel=0.05) and err[:, 1].std() == pytest.approx(0.5, rel=0.05)
    assert err[:, 2].std() == pytest.approx(0.1, rel=0.05) and err[:, 3].std() == pytest.approx(0.2, rel=0.05)


def test_noise_never_touches_the_simulation():
    clean, noisy = make_env(), make_env(perception_noise={"enabled": True, "position_sigma": 1.0})
    for e in (clean, noisy):
        e.reset(seed=2)
        for _ in range(10):
            e.step(C)
    np.testing.assert_array_equal(clean.sim.vehicles.s[: clean.sim.n], noisy.sim.vehicles.s[: noisy.sim.n])


def test_path_noise_moves_the_active_along_its_bezier_path():
    env = make_env(path_noise={"enabled": True, "control_sigma": 2.0})
    env.reset(seed=5)
    active = env.actives[0]
    assert active.vehicle_id in env.sim.paths
    route = env.roundabout.routes[active.route]
    assert np.hypot(*(active.path[-1] - route.path.end)) < 1e-6  # the curve rejoins the route
    deviation = []
    for _ in range(40):
        *_, terminated, truncated, _info = env.step(P)
        if terminated or truncated:
            break
        row = env.row(active)
        exact = route.path.points(np.array([env.sim.vehicles.s[row]]))[0]
        deviation.append(np.hypot(*(env.sim.view.xy[row] - exact)))
    assert max(deviation) > 0.05


def test_several_actives_as_vecenv_slots():
    venv = MultiActiveVecEnv({"task": {"scenario": "train", "actives": 3, "time_limit": 4.0}})
    obs = venv.reset()
    assert obs["image"].shape == (3, 16, 84, 84)
    assert sorted(a.entry for a in venv.env.actives) == [0, 1, 2]
    ended = 0
    for _ in range(25):
        obs, rewards, dones, infos = venv.step(np.array([NP, NP, NP]))
        for done, info in zip(dones, infos):
            if done:
                ended += 1
                assert "terminal_observation" in info and info["outcome"] in ("reach", "crash", "time_over")
    assert ended >= 3 and rewards.shape == (3,)
    assert len(venv.env.actives) == 3 and all(a.outcome is None for a in venv.env.actives)
    with pytest.raises(RuntimeError, match="MultiActiveVecEnv"):
        venv.env.step(P)


def circulating(env, lag_distance, speed):
    """A passive circulating towards the active's zone, ``lag_distance`` m before its merge point."""
    sim, active = env.sim, env.actives[0]
    t = sim.table
    leg = active.entry
    route = int(np.flatnonzero(np.isfinite(t.span_start[:, leg]) & ~t.span_entering[:, leg])[0])
    s = t.span_end[route, leg] - lag_distance - 2.25
    return sim.add_vehicle(route, float(s), speed, length=4.5, external=True)


def test_conflict_rule_watches_only_what_could_conflict(env):
    place_active(env, 2.0)
    vid = circulating(env, 15.0, 6.0)
    assert ConflictRulePolicy(25.0, env).act() == NP
    far = ConflictRulePolicy(5.0, env).act()
    assert far == P
    env.sim.remove_vehicle(vid)
    # A passive that leaves at the active's own leg does not cross its zone: no conflict.
    exit_route = env.roundabout.route(2, 0)
    env.sim.add_vehicle(exit_route.index, exit_route.diverge_s - 6.0, 6.0, external=True)
    assert ConflictRulePolicy(25.0, env).act() == P
    assert RuleBasedPolicy(25.0, env).act() == NP  # the paper's rule: any vehicle near


def test_paper_rule_any_vehicle_within_the_distance_until_the_yield_line(env):
    sim = env.sim
    row = place_active(env, 5.0)
    # A car leaving at another leg, 12 m away: no conflict, but the paper's rule waits for a free roundabout.
    other = env.roundabout.route(1, 2)
    vid = sim.add_vehicle(other.index, other.length - 30.0, 0.0, external=True)
    d = float(np.hypot(*(sim.view.xy[sim.row_of(vid)] - sim.view.xy[row])))
    assert RuleBasedPolicy(d + 0.5, env).act() == NP and RuleBasedPolicy(d - 0.5, env).act() == P
    # A car queued behind on the active's own approach does not count.
    sim.remove_vehicle(vid)
    sim.add_vehicle(int(sim.vehicles.route[row]), float(sim.vehicles.s[row]) - 6.0, 0.0, external=True)
    assert RuleBasedPolicy(25.0, env).act() == P
    # Stopped at the line it still waits; once it has entered, the maneuver has started: Permitted whatever
    # is near.
    circulating(env, 3.0, 6.0)
    assert RuleBasedPolicy(25.0, env).act() == NP
    place_active(env, -0.5)
    assert RuleBasedPolicy(25.0, env).act() == NP
    row = place_active(env, -env.task.simulation.commit_distance - 0.5)
    sim.vehicles.committed[row] = True
    assert RuleBasedPolicy(25.0, env).act() == P


@pytest.mark.parametrize("spec, state", [("permitted", P), ("caution", C), ("wait", NP)])
def test_constant_policies(env, spec, state):
    policy = make_policy(spec, env)
    assert {policy.act() for _ in range(5)} == {state}


@pytest.mark.parametrize("lag, expected", [(3.0, NP), (8.0, P)])
def test_critical_gap_policy(env, lag, expected):
    place_active(env, 1.0)
    circulating(env, 6.0 * lag, 6.0)
    assert CriticalGapPolicy(5.0, env).act() == expected


@pytest.mark.parametrize("lag, expected", [(3.2, NP), (3.8, P)])
def test_critical_gap_as_a_style_pair(env, lag, expected):
    # the fixture's active has aggressiveness 0.25: gap:4,2 gives it 4 + (2 - 4) * 0.25 = 3.5 s
    place_active(env, 1.0)
    circulating(env, 6.0 * lag, 6.0)
    policy = make_policy("gap:4,2", env)
    assert policy.name == "gap:4,2" and policy.critical_gap_for(0.25) == 3.5
    assert policy.critical_gap_for(-1.0) == 4.0 and policy.critical_gap_for(2.0) == 2.0  # clipped, as styles
    assert policy.act() == expected


def test_policy_specs():
    assert make_policy("rule:25").threshold == 25.0 and make_policy("gap:4.5").critical_gap == 4.5
    with pytest.raises(ValueError, match="'greedy'"):
        make_policy("greedy")
    with pytest.raises(ValueError, match="rule:-3"):
        make_policy("rule:-3")
    with pytest.raises(FileNotFoundError):
        make_policy("missing.zip")
    with pytest.raises(ValueError, match="'4,2,1' is not a pair"):
        make_policy("gap:4,2,1")
    with pytest.raises(ValueError, match=r"critical gap 0.0 is not allowed"):
        make_policy("gap:4,0")


def test_evaluation_is_worker_independent(tmp_path):
    from hwround.evaluation import evaluate, write_results

    one = evaluate(["rule:20"], "train", episodes=3, levels=["low"], workers=1, progress=False)
    two = evaluate(["rule:20"], "train", episodes=3, levels=["low"], workers=2, progress=False)
    assert one[1] == two[1] and one[0][0].episodes == 3 and one[0][-1].level == "mean"
    rates = one[0][0]
    assert rates.reaches + rates.crashes + rates.time_overs == pytest.approx(1.0)
    paths = write_results(*one, tmp_path, "x", "hwround evaluate ...", {})
    assert all(p.stat().st_size > 0 for p in paths)


@pytest.mark.parametrize("spec", ["models/train_da3c_scratch.zip", "gap:3"])
def test_chunks_side_by_side_give_the_records_of_chunks_one_by_one(spec, monkeypatch):
    """evaluate(batch=3): a model decides for 3 chunks in one forward pass, a baseline for each in turn; the
    records are those of the chunks run one at a time (here exactly: no near-tie on these episodes)."""
    from dataclasses import asdict

    from hwround.evaluation import evaluate, protocol
    from hwround.outputs import json_safe

    monkeypatch.setattr(protocol, "CHUNK", 2)  # 4 chunks of 2 episodes (one of them ends early: 7 episodes)
    args = ([spec], "train", 7, ["high"])
    one = evaluate(*args, workers=1, progress=False)
    side_by_side = evaluate(*args, workers=1, progress=False, batch=3)
    assert [json_safe(asdict(s)) for s in side_by_side[0]] == [json_safe(asdict(s)) for s in one[0]]
    assert [r.episode for r in one[1]] == list(range(7))
    as_data = [json_safe(asdict(r)) for r in one[1]]  # NaN (a line never crossed) as None: equal to itself
    assert [json_safe(asdict(r)) for r in side_by_side[1]] == as_data
    with pytest.raises(ValueError, match="batch = 0 is not allowed"):
        evaluate(*args, workers=1, progress=False, batch=0)
    groups = list(protocol._groups([("a", 0), ("a", 1), ("a", 2), ("b", 0)], 2))
    assert groups == [(("a", 0), ("a", 1)), (("a", 2),), (("b", 0),)]  # one policy per group


def test_a_killed_evaluation_resumes_from_its_checkpoint_with_the_same_table(tmp_path, monkeypatch):
    from hwround.evaluation import evaluate, protocol

    monkeypatch.setattr(protocol, "CHUNK", 1)  # three chunks of one episode
    args = (["rule:20"], "train", 3, ["low"])
    full = evaluate(*args, workers=1, progress=False)
    run_chunk, calls = protocol.run_chunk, []

    def killed_at_the_second_chunk(job):
        calls.append(job[4])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return run_chunk(job)

    checkpoint = tmp_path / "x.partial.jsonl"
    monkeypatch.setattr(protocol, "run_chunk", killed_at_the_second_chunk)
    with pytest.raises(KeyboardInterrupt):
        evaluate(*args, workers=1, progress=False, checkpoint=checkpoint)
    assert len(checkpoint.read_text().splitlines()) == 2  # the header and the first chunk
    with checkpoint.open("a") as fh:
        fh.write('{"job": ["rule:20", "low", 1], "rec')  # a line torn by the kill
    calls.clear()
    monkeypatch.setattr(protocol, "run_chunk", lambda job: calls.append(job[4]) or run_chunk(job))
    resumed = evaluate(*args, workers=1, progress=False, checkpoint=checkpoint)
    assert calls == [1, 2] and resumed == full  # only the unfinished chunks ran; the same records and table
    chunks = [json.loads(line)["job"] for line in checkpoint.read_text().splitlines()[1:]]
    assert chunks == [["rule:20", "low", c] for c in (0, 1, 2)]  # the torn line is gone
    with pytest.raises(ValueError, match=r"another evaluation \(differs in: seed\); run that evaluation's command"):
        evaluate(*args, workers=1, seed=1, progress=False, checkpoint=checkpoint)


def test_single_active_entry_is_drawn_per_episode():
    env = make_env(scenario="campus")
    entries = {env.reset(seed=s)[1]["entry"] for s in range(12)}
    assert len(entries) >= 4  # campus has 5 legs
    assert env.reset(seed=0, options={"entry": 3})[1]["entry"] == 3
    with pytest.raises(ValueError, match="entry 7"):
        env.reset(seed=0, options={"entry": 7})


def test_each_active_sees_its_own_path():
    venv = MultiActiveVecEnv({"task": {"scenario": "train", "actives": 3}})
    obs = venv.reset()
    env = venv.env
    c = 41
    for k in range(len(env.actives)):
        path_layer = obs["image"][k][-3]  # newest frame: navigable, path, obstacles, stop line
        assert path_layer[c, c] == 255  # every active stands on its own path
    a, b = (env._frame(x)[1] for x in env.actives[:2])
    assert not np.array_equal(a, b)


def test_continuous_traffic_between_episodes():
    env = RoundaboutInsertionEnv()
    env.reset(seed=3)
    warm = env.sim.time
    assert warm == pytest.approx(env.task.warmup)
    for _ in range(10):
        env.step(int(OutputState.NOT_PERMITTED))
    running = env.sim.time
    env.reset()  # no seed: the next active enters the running traffic, no new warmup
    assert env.sim.time == pytest.approx(running)
    assert len(env.actives) == 1 and env.sim.n_passive > 0
    env.reset(seed=3)  # a seed always starts anew
    assert env.sim.time == pytest.approx(warm)
    env.reset(options={"keep_traffic": False})
    assert env.sim.time == pytest.approx(warm)

    fresh = RoundaboutInsertionEnv(config={"task": {"continuous_traffic": False}})
    fresh.reset(seed=3)
    fresh.step(int(OutputState.NOT_PERMITTED))
    fresh.reset()
    assert fresh.sim.time == pytest.approx(fresh.task.warmup)


def test_cached_static_layers_equal_a_fresh_rasterization():
    env = RoundaboutInsertionEnv()
    env.reset(seed=0, options={"entry": 1, "exit": 2})
    first = env.actives[0].static
    env.reset(options={"entry": 1, "exit": 2})
    active = env.actives[0]
    assert active.static is first  # rasterized once per route
    drawn = env.observer.raster.draw_episode(active.path, env.roundabout.stop_lines[1], env.task.observation)
    np.testing.assert_array_equal(first, drawn)


def test_a_subclass_changes_the_task_through_the_hooks_step_calls():
    from hwround.envs import RoundaboutInsertionEnv

    class Halved(RoundaboutInsertionEnv):
        def _reward(self, rewards):
            return 0.5 * super()._reward(rewards)

        def _is_truncated(self, active):
            return self.steps >= 3

        def _info(self, active, terms):
            return {**super()._info(active, terms), "mine": True}

    config = {"task": {"scenario": "train", "level": "low"}}
    plain, halved = RoundaboutInsertionEnv(config=config), Halved(config=config)
    plain.reset(seed=4)
    halved.reset(seed=4)
    for k in range(3):
        _, r, _, _, info = plain.step(1)
        _, r2, terminated, truncated, info2 = halved.step(1)
        assert r2 == 0.5 * r and info2["mine"] and set(info) < set(info2)
        assert truncated == (k == 2) and not terminated
