"""Recorded traffic (hwround.replay) on the project's own map and recordings: the INTERACTION track format, tracks
put on routes, their replay as passives, the decision sequences and labels, and the replay's fidelity (a
critical-gap active's own recorded episodes, replayed, get the same decisions back)."""

import json

import numpy as np
import pytest

pytest.importorskip("lanelet2")

from hwround.baselines import make_policy  # noqa: E402
from hwround.cli import main  # noqa: E402
from hwround.envs import RoundaboutInsertionEnv  # noqa: E402
from hwround.replay import (  # noqa: E402
    ReplayInsertionEnv,
    Track,
    TrackRecorder,
    decision_sequences,
    load_tracks,
    match_tracks,
    replay_decisions,
    write_tracks,
)
from hwround.replay.replay import project  # noqa: E402
from hwround.scenarios import make_scenario  # noqa: E402
from hwround.scenarios.lanelet import export_lanelet_map  # noqa: E402


@pytest.fixture(scope="module")
def osm(tmp_path_factory):
    return str(export_lanelet_map(make_scenario("train"), tmp_path_factory.mktemp("map") / "train.osm"))


@pytest.fixture(scope="module")
def own_episodes(osm, tmp_path_factory):
    """Episodes of a gap:3 active (aggressiveness 0.5) in rule-based traffic, recorded with the active."""
    env = RoundaboutInsertionEnv(config={"task": {"scenario": osm, "level": "high", "aggressiveness": [0.5, 0.5]}})
    recorder = TrackRecorder(external=True)
    env.step_hooks.append(lambda e: recorder.sample(e.sim))
    policy, actives = make_policy("gap:3", env), []
    for episode in range(12):
        env.reset(seed=0 if episode == 0 else None)  # continuous traffic: one clock for the recording
        actives.append(env.actives[0].vehicle_id + 1)
        done = False
        while not done:
            _, _, done, _, _ = env.step(policy.act())
    path = write_tracks(recorder.tracks(), tmp_path_factory.mktemp("tracks") / "own.csv")
    return path, actives


def test_track_files_are_read_in_the_world_frame(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text(
        "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n"
        "1,1,100,car,1000.5,1003.0,-5.0,-4.0,-2.5,4.61,1.81\n"
        "1,2,200,car,1000.0,1002.6,-5.0,-4.0,-2.5,4.61,1.81\n"
        "2,1,100,pedestrian/bicycle,3.0,4.0,0,0,0,1,1\n"
    )
    (track,) = load_tracks(path)  # the pedestrian is left out
    assert track.track_id == 1 and track.t.tolist() == [0.1, 0.2] and (track.length, track.width) == (4.61, 1.81)
    assert track.xy[0].tolist() == [1000.5, -1003.0] and track.velocity[0].tolist() == [-5.0, 4.0]
    assert track.heading[0] == 2.5 and track.speed[0] == pytest.approx(np.hypot(5, 4))
    again = load_tracks(write_tracks([track], tmp_path / "again.csv"))[0]
    assert np.allclose(again.xy, track.xy) and np.allclose(again.heading, track.heading)


def test_bad_track_files_are_refused_by_name(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.csv"):
        load_tracks(tmp_path / "nowhere.csv")
    (tmp_path / "cols.csv").write_text("track_id,x,y\n1,2,3\n")
    with pytest.raises(ValueError, match="missing"):
        load_tracks(tmp_path / "cols.csv")
    (tmp_path / "nan.csv").write_text(
        "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n1,1,100,car,a,2,0,0,0,4,2\n"
    )
    with pytest.raises(ValueError, match="line 2"):
        load_tracks(tmp_path / "nan.csv")


def test_pose_at_interpolates_and_turns_the_short_way():
    track = Track(
        1,
        "car",
        np.array([0.0, 1.0]),
        np.array([[0.0, 0.0], [10.0, 0.0]]),
        np.array([[10.0, 0.0], [10.0, 0.0]]),
        np.array([3.0, -3.0]),
        4.5,
        1.8,
    )
    xy, heading, speed = track.pose_at(0.25)
    assert xy.tolist() == [2.5, 0.0] and speed == 10.0
    assert heading == pytest.approx(3.0 + 0.25 * (2 * np.pi - 6.0))  # through pi, not through 0


def test_projection_on_a_polyline_hand_values():
    points = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    arcs = np.array([0.0, 10.0, 20.0])
    along, distance = project(np.array([[4.0, 1.0], [11.0, 7.0], [-3.0, 0.0]]), points, arcs)
    assert along.tolist() == pytest.approx([4.0, 17.0, 0.0]) and distance.tolist() == pytest.approx([1.0, 1.0, 3.0])


def _on_route(roundabout, route, s, t, track_id=1):
    xy = route.path.points(s)
    v = np.gradient(s, t)
    h = route.path.headings(s)
    return Track(track_id, "car", t, xy, np.stack([v * np.cos(h), v * np.sin(h)], 1), h, 4.5, 1.8)


def test_the_recorded_driver_stays_until_it_starts_its_entry(osm):
    """A car that rolls up, stands 2 s at its line and drives off: stay until the last standing frame."""
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    stop = route.stop_s - 4.5 / 2 - 0.2  # its centre when its front is 0.2 m before the line
    t = np.round(np.arange(0.0, 10.0, 0.1), 1)
    s = np.where(t < 3.0, stop - 5.0 * (3.0 - t) + 1.25 * (3.0 - t) ** 2, stop)  # 5 m/s, braking to a stand at 3 s
    s = np.where(t > 5.0, stop + 1.0 * (t - 5.0) ** 2, s)  # standing until 5 s, then 2 m/s^2
    (seq,) = decision_sequences(roundabout, match_tracks(roundabout, [_on_route(roundabout, route, s, t)]))
    arrival = t[np.flatnonzero(s + 2.25 >= route.stop_s - 3.0)[0]]
    crossing = t[np.flatnonzero(s + 2.25 >= route.stop_s + 0.5)[0]]
    assert seq.times[0] == pytest.approx(arrival) and seq.times[-1] <= crossing + 1e-9
    first_enter = seq.times[seq.human_enters.index(True)]
    assert first_enter == pytest.approx(5.0, abs=0.21) and not any(seq.human_enters[: seq.human_enters.index(True)])
    assert all(seq.human_enters[seq.human_enters.index(True) :])


def _stop_and_go(t, at, arrive, leave, speed=5.0, brake_time=2.0, accel=1.0):
    """Centre arc lengths: cruising at ``speed``, braking evenly to a stand at ``at`` by ``arrive`` (over
    ``brake_time``), standing until ``leave``, then speeding up at ``accel``."""
    left = np.clip(arrive - t, 0.0, None)  # time left until the stand
    braking = at - speed * np.minimum(left, brake_time) ** 2 / (2 * brake_time)
    cruising = at - speed * brake_time / 2 - speed * (left - brake_time)
    s = np.where(left > brake_time, cruising, braking)
    return np.where(t > leave, at + accel * (t - leave) ** 2, s)


def test_a_queued_car_waits_for_the_one_ahead_not_for_a_gap(osm):
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    t = np.round(np.arange(0.0, 14.0, 0.1), 1)
    line = route.stop_s - 2.25  # a centre whose front is at the line
    lead = _stop_and_go(t, line - 0.1, 4.0, 6.0)  # stands at the line from 4 s to 6 s
    back = _stop_and_go(t, line - 6.5, 5.0, 8.0)  # queued behind it from 5 s, off at 8 s
    tracks = [_on_route(roundabout, route, lead, t, 1), _on_route(roundabout, route, back, t, 2)]
    recorded = match_tracks(roundabout, tracks)
    # Within 8 m of the line, the second car stands near it, but behind the first: not a wait for a gap. When
    # the first has merged it is already rolling (over 1.5 m/s): no sequence.
    sequences = decision_sequences(roundabout, recorded, arrival_distance=8.0)
    assert [s.track_id for s in sequences] == [1]


def test_replayed_vehicles_are_where_the_recording_has_them(osm, own_episodes):
    roundabout = make_scenario(osm)
    recorded = match_tracks(roundabout, load_tracks(own_episodes[0]))
    assert len(recorded) == len(load_tracks(own_episodes[0])) and max(r.distance for r in recorded) < 0.05
    env = ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}})
    env.start(0, 20.0, 0.5, 9.5)
    for _ in range(10):
        env.step(1)
        now = env.recording_time()
        for row in range(env.sim.n):
            k = env.recorded_index(int(env.sim.vehicles.id[row]))
            expected = recorded[k].track.pose_at(now)[0]
            assert np.hypot(*(env.sim.view.xy[row] - expected)) < 0.3


def test_an_active_replayed_in_its_own_recording_decides_as_it_did(osm, own_episodes):
    path, actives = own_episodes
    roundabout = make_scenario(osm)
    recorded = match_tracks(roundabout, load_tracks(path))
    sequences = [s for s in decision_sequences(roundabout, recorded) if s.track_id in actives]
    assert sequences
    env = ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}})
    result = replay_decisions(env, "gap:3", sequences, 0.5, progress=False)
    assert result.frames == sum(len(s.times) for s in sequences) and result.match >= 0.9
    wait = replay_decisions(env, "wait", sequences, 0.5, progress=False)
    assert wait.agent_enters_human_stays == 0 and wait.match < result.match


def test_cli_replay_writes_the_table(osm, own_episodes, tmp_path, capsys):
    args = ["replay", "--map", osm, "--tracks", str(own_episodes[0]), "--policy", "gap:3", "caution"]
    assert main([*args, "--aggressiveness", "0.5", "--video", "1", "--out", str(tmp_path), "--no-progress"]) == 0
    videos = sorted((tmp_path / "videos").rglob("*.mp4"))
    assert [v.parent.name for v in videos] == ["caution_a0.5", "gap3_a0.5"] and all(v.stat().st_size for v in videos)
    data = json.loads((tmp_path / "replay.json").read_text())
    assert [r["policy"] for r in data["results"]] == ["gap:3", "caution"] and data["sequences"] > 0
    assert "hwround replay" in (tmp_path / "replay.md").read_text()
    # With labels: the policy against each of the paper's three profiles too.
    from hwround.replay.labels import write_labels

    sequences = decision_sequences(make_scenario(osm), match_tracks(make_scenario(osm), load_tracks(own_episodes[0])))
    labels = {
        "labeller": "all-stay",
        "sequences": [
            {"track_id": q.track_id, "entry": q.entry, "times": list(q.times), "enter": [False] * len(q.times)}
            for q in sequences
        ],
    }
    path = write_labels(labels, tmp_path / "labels.json")
    again = [*args[:-1], "--labels", str(path), "--aggressiveness", "0.5", "--out", str(tmp_path), "--no-progress"]
    assert main(again) == 2  # another command's replay.md is kept...
    assert "refusing to replace" in capsys.readouterr().err
    assert main([*again, "--force"]) == 0  # ...unless it is to be replaced
    rows = json.loads((tmp_path / "replay.json").read_text())["results"]
    assert [r["reference"] for r in rows] == ["recorded drivers", "profile >=75%", "profile >=50%", "profile >0%"]
    assert all(r["agent_stays_human_enters"] == 0 for r in rows[1:])  # nobody of the profiles ever enters
    assert main(["replay", "--map", osm, "--tracks", str(tmp_path / "none.csv"), "--policy", "gap:3"]) == 2
    assert "none.csv" in capsys.readouterr().err


def test_the_labelling_interface_records_the_held_key_per_frame(osm, own_episodes, monkeypatch, tmp_path):
    import pygame

    from hwround.replay.labels import label_sequences, load_labels, profiles, with_profile, write_labels

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    roundabout = make_scenario(osm)
    recorded = match_tracks(roundabout, load_tracks(own_episodes[0]))
    sequences = decision_sequences(roundabout, recorded)[:2]
    env = ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}})
    # Scripted keys: space pressed at the 3rd frame of the first sequence and released at its 5th; then
    # pressed again at the 2nd frame of the second sequence and held to its end.
    n0 = len(sequences[0].times)
    script = {
        2: [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE)],
        4: [pygame.event.Event(pygame.KEYUP, key=pygame.K_SPACE)],
        n0 + 1: [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE)],
    }
    calls = iter(range(10**6))
    labels = label_sequences(
        env, sequences, "tester", events=lambda: script.get(next(calls), []), speed=0.0, size=(320, 320)
    )
    first, second = (s["enter"] for s in labels["sequences"])
    assert first[:2] == [False, False] and first[2:4] == [True, True] and not any(first[4:])
    assert second[0] is False and all(second[1:]) and len(second) == len(sequences[1].times)
    # Two more people: profiles at each frame by the share who would enter.
    paths = [write_labels(labels, tmp_path / "a.json")]
    for name, value in (("b", True), ("c", False)):
        other = {
            "labeller": name,
            "sequences": [{**s, "enter": [value] * len(s["enter"])} for s in labels["sequences"]],
        }
        paths.append(write_labels(other, tmp_path / f"{name}.json"))
    p = profiles(load_labels(paths))
    key = (sequences[0].track_id, round(sequences[0].times[2], 3))  # a, b enter; c stays: 2/3
    assert (p[">=75%"][key], p[">=50%"][key], p[">0%"][key]) == (False, True, True)
    key = (sequences[0].track_id, round(sequences[0].times[0], 3))  # only b: 1/3
    assert (p[">=75%"][key], p[">=50%"][key], p[">0%"][key]) == (False, False, True)
    seqs = with_profile(sequences, p[">=50%"])
    assert seqs[0].human_enters == tuple(first) and seqs[1].human_enters == tuple(second)


def test_bad_labels_files_are_refused(tmp_path):
    from hwround.replay.labels import load_labels

    (tmp_path / "bad.json").write_text('{"labeller": "x", "sequences": [{"times": [0.1], "enter": []}]}')
    with pytest.raises(ValueError, match="not a labels file"):
        load_labels([tmp_path / "bad.json"])
    with pytest.raises(FileNotFoundError, match="none.json"):
        load_labels([tmp_path / "none.json"])


def test_the_oracle_runs_on_a_replay(osm, own_episodes):
    """Usable wherever a policy spec is: its rollouts run on exact copies of the replay (which hold the ego at its
    recorded poses, so the recorded future is what the oracle foresees)."""
    roundabout = make_scenario(osm)
    recorded = match_tracks(roundabout, load_tracks(own_episodes[0]))
    sequences = decision_sequences(roundabout, recorded)
    env = ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}})
    result = replay_decisions(env, "oracle", sequences[:2], 0.5, progress=False)
    assert result.sequences == 2 and result.frames > 0
