"""Recorded traffic (hwround.replay) on the project's own map and recordings: the INTERACTION track format, tracks
put on routes, their replay as passives, the decision sequences and labels, and the replay's fidelity (a
critical-gap active's own recorded episodes, replayed, get the same decisions back)."""

import json

import numpy as np
import pytest

pytest.importorskip("lanelet2")

from hwround.baselines import make_policy
from hwround.cli import main
from hwround.envs import RoundaboutInsertionEnv
from hwround.replay import (
    ReplayInsertionEnv,
    Track,
    TrackRecorder,
    decision_sequences,
    load_tracks,
    match_tracks,
    replay_decisions,
    write_tracks,
)
from hwround.replay.agreement import Confusion
from hwround.replay.decisions import (
    FIRST_SEEN_AT_LINE,
    NOT_SEEN_CROSSING,
    ROLLS_THROUGH,
    census,
    find_sequences,
)
from hwround.replay.replay import project
from hwround.scenarios import make_scenario
from hwround.scenarios.lanelet import export_lanelet_map
from hwround.task.actions import OutputState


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
    with pytest.raises(FileNotFoundError, match=r"nowhere.csv"):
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


def test_the_wait_starts_at_the_stop_before_the_line_and_stays_until_the_go_instant(osm):
    """A car that brakes from 5 m/s to a stand with its front 5 m before the line (as INTERACTION's drivers stop),
    stands 2 s and drives off: its frames start when it is slow within 6 m of the line, stay until the last
    standing frame, enter until its front is 0.5 m past the line."""
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    t = np.round(np.arange(0.0, 16.0, 0.1), 1)
    s = _stop_and_go(t, route.stop_s - 2.25 - 5.0, 6.0, 8.0)  # centre; the front is 2.25 m ahead of it
    sequences, left_out = find_sequences(roundabout, match_tracks(roundabout, [_on_route(roundabout, route, s, t)]))
    assert left_out == {} and len(sequences) == 1
    (seq,) = sequences
    front, speed = s + 2.25, np.gradient(s, t)
    stop = t[np.flatnonzero((front >= route.stop_s - 6.0) & (speed <= 1.5))[0]]
    crossing = t[np.flatnonzero(front >= route.stop_s + 0.5)[0]]
    assert seq.times[0] == pytest.approx(stop) and crossing - 0.2 < seq.times[-1] <= crossing + 1e-9
    first_enter = seq.human_enters.index(True)
    assert seq.times[first_enter] == pytest.approx(8.0, abs=0.21)
    assert not any(seq.human_enters[:first_enter]) and all(seq.human_enters[first_enter:])
    assert first_enter >= 10  # 2 s standing and more braking: stay frames, which a 3 m arrival would not have had


def test_vehicles_first_seen_at_their_line_are_left_out_and_counted(osm):
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    t = np.round(np.arange(0.0, 16.0, 0.1), 1)
    s = _stop_and_go(t, route.stop_s - 2.25 - 5.0, 6.0, 8.0)
    late = t >= 5.8  # first recorded while braking, 5 m before its line
    tracks = [_on_route(roundabout, route, s, t, 1), _on_route(roundabout, route, s[late], t[late], 2)]
    rolling = route.stop_s - 30.0 + 6.0 * t  # never slower than 6 m/s
    tracks.append(_on_route(roundabout, route, rolling, t, 3))
    short = t <= 6.5  # recorded until it stands: never seen crossing
    tracks.append(_on_route(roundabout, route, s[short], t[short], 4))
    recorded = match_tracks(roundabout, tracks)
    sequences, left_out = find_sequences(roundabout, recorded)
    assert [q.track_id for q in sequences] == [1]
    assert {recorded[k].track.track_id: why for k, why in left_out.items()} == {
        2: FIRST_SEEN_AT_LINE,
        3: ROLLS_THROUGH,
        4: NOT_SEEN_CROSSING,
    }
    (row, total) = census(roundabout, {"": 4}, recorded, sequences, left_out)
    assert (row.vehicles, row.on_routes, row.sequences) == (4, 4, 1)
    assert (row.first_seen_at_line, row.rolls_through, row.not_seen_crossing) == (1, 1, 1)
    assert row.stay_frames + row.enter_frames == len(sequences[0].times) and total.sequences == 1
    assert row.covered == 3  # tracks 1, 3 and 4 start 20 m or more before the line; track 2 does not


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
    t = np.round(np.arange(0.0, 20.0, 0.1), 1)
    line = route.stop_s - 2.25  # a centre whose front is at the line
    lead = _stop_and_go(t, line - 0.1, 4.0, 6.0)  # stands at the line from 4 s to 6 s
    back = _stop_and_go(t, line - 6.5, 5.0, 14.0)  # queued behind it from 5 s, off at 14 s
    tracks = [_on_route(roundabout, route, lead, t, 1), _on_route(roundabout, route, back, t, 2)]
    recorded = match_tracks(roundabout, tracks)
    # The second car stands 6.5 m before the line: beyond the default 6 m, no stop at the line.
    assert [s.track_id for s in decision_sequences(roundabout, recorded)] == [1]
    # Within 8 m it stands from 5 s, but behind the first: its wait starts only when the first has merged.
    _first, second = decision_sequences(roundabout, recorded, stop_distance=8.0)
    rear = lead - 2.25
    merged = t[np.flatnonzero(rear >= route.merge_s)[0]]
    assert second.track_id == 2 and second.times[0] == pytest.approx(merged, abs=0.11) and second.times[0] > 6.0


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


def _labelling(osm, own_episodes, monkeypatch, n):
    """The replay env of the first recording and its first ``n`` decision sequences, drawn offscreen."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    roundabout = make_scenario(osm)
    recorded = match_tracks(roundabout, load_tracks(own_episodes[0]))
    sequences = decision_sequences(roundabout, recorded)[:n]
    return ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}}), sequences


def test_the_labelling_interface_records_the_held_key_per_frame(osm, own_episodes, monkeypatch, tmp_path):
    import pygame

    from hwround.replay.labels import label_sequences, load_labels, profiles, with_profile, write_labels

    env, sequences = _labelling(osm, own_episodes, monkeypatch, 2)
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
    key = (*sequences[0].key, round(sequences[0].times[2], 3))  # a, b enter; c stays: 2/3
    assert (p[">=75%"][key], p[">=50%"][key], p[">0%"][key]) == (False, True, True)
    key = (*sequences[0].key, round(sequences[0].times[0], 3))  # only b: 1/3
    assert (p[">=75%"][key], p[">=50%"][key], p[">0%"][key]) == (False, False, True)
    seqs = with_profile(sequences, p[">=50%"])
    assert seqs[0].human_enters == tuple(first) and seqs[1].human_enters == tuple(second)
    # Agreement between labellers, pair by pair: b always enters and c never, so they agree on no frame and
    # kappa is 0; a agrees with b on its enter frames.
    from hwround.replay.labels import labeller_agreement

    ab, ac, bc = labeller_agreement(load_labels(paths))
    n = len(first) + len(second)
    assert ab["labellers"] == ["tester", "b"] and ab["frames"] == n
    assert ab["agreement"] == pytest.approx((sum(first) + sum(second)) / n)
    assert ac["agreement"] == pytest.approx(1 - ab["agreement"])
    assert (bc["frames"], bc["agreement"], bc["kappa"]) == (n, 0.0, 0.0)


def test_labels_are_written_sequence_by_sequence_and_ctrl_c_stops_as_escape(osm, own_episodes, monkeypatch, tmp_path):
    """A kill loses at most the sequence being labelled; Ctrl-C keeps what was labelled, with no traceback."""
    import os
    import signal

    from hwround.replay.labels import label_sequences, load_labels, write_labels

    env, sequences = _labelling(osm, own_episodes, monkeypatch, 3)
    n0 = len(sequences[0].times)
    calls = iter(range(10**6))
    written = []
    before = signal.getsignal(signal.SIGINT)  # pytest-xdist's workers ignore SIGINT; a plain run has Python's

    def events():
        if next(calls) == n0 + 1:  # the second frame of the second sequence: the person presses Ctrl-C
            os.kill(os.getpid(), signal.SIGINT)
        return []

    def on_sequence(so_far):
        written.append(len(so_far["sequences"]))
        write_labels(so_far, tmp_path / "labels.json", {"map": osm})

    labels = label_sequences(
        env, sequences, "tester", events=events, speed=0.0, size=(160, 160), on_sequence=on_sequence
    )
    assert written == [1, 2]  # the first sequence was on disk before the second began
    kept = load_labels([tmp_path / "labels.json"])[0]["sequences"]
    assert [len(q["enter"]) for q in kept] == [n0, 1] == [len(q["enter"]) for q in labels["sequences"]]
    assert signal.getsignal(signal.SIGINT) == before  # the handler is given back


def test_a_wait_that_no_recorded_vehicle_explains_is_left_out_and_counted(osm, own_episodes, tmp_path):
    """A recorded car that stands at its line for 5 s with the ring empty waits for what the recording lacks (a
    pedestrian): the test leaves it out and the census counts it; ``--unexplained-wait 0`` keeps it."""
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    stop = route.stop_s - 3.0 - 2.25  # front 3 m before the line
    t = np.round(np.arange(0.0, 24.0, 0.1), 1)
    # 30 m braking to a stop by 8 s, 5 s standing, then away at 1.5 m/s^2.
    approach, away = (
        stop - 30.0 * np.clip(1.0 - t / 8.0, 0.0, 1.0) ** 2,
        stop + 0.75 * np.clip(t - 13.0, 0.0, None) ** 2,
    )
    s = np.where(t < 13.0, approach, away)
    xy, heading = route.path.points(s), route.path.headings(s)
    v = np.gradient(s, t)
    track = Track(1, "car", t, xy, np.stack([v * np.cos(heading), v * np.sin(heading)], axis=1), heading, 4.5, 1.8)
    path = write_tracks([track], tmp_path / "alone.csv")
    argv = ["replay", "--map", osm, "--tracks", str(path), "--policy", "wait", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 2  # nothing left to test: refused after the census
    assert main([*argv, "--out", str(tmp_path / "b"), "--unexplained-wait", "0"]) == 0
    census_all = json.loads((tmp_path / "b" / "replay.json").read_text())["census"][-1]
    assert (census_all["sequences"], census_all["waits_for_unrecorded"]) == (1, 0)


def test_bad_labels_files_are_refused(tmp_path):
    from hwround.replay.labels import load_labels

    (tmp_path / "bad.json").write_text('{"labeller": "x", "sequences": [{"times": [0.1], "enter": []}]}')
    with pytest.raises(ValueError, match="not a labels file"):
        load_labels([tmp_path / "bad.json"])
    with pytest.raises(FileNotFoundError, match=r"none.json"):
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


def test_each_recording_is_replayed_on_its_own_clock(osm, own_episodes, tmp_path, capsys):
    """Two files with the same track ids and timestamps (as every INTERACTION file starts at 0 and track 1): the
    replay puts only the ego's recording on the road, and names vehicles by (file, track id)."""
    roundabout = make_scenario(osm)
    path = own_episodes[0]
    copy = tmp_path / "other.csv"
    copy.write_text(path.read_text())
    tracks = load_tracks(path) + load_tracks(copy)
    recorded = match_tracks(roundabout, tracks)
    sequences, left_out = find_sequences(roundabout, recorded)
    one = decision_sequences(roundabout, match_tracks(roundabout, load_tracks(path)))
    assert len(sequences) == 2 * len(one) and len({s.key for s in sequences}) == len(sequences)
    rows = census(roundabout, {path.name: len(tracks) // 2, copy.name: len(tracks) // 2}, recorded, sequences, left_out)
    assert [r.recording for r in rows] == [path.name, copy.name, "all"]
    assert rows[0].sequences == rows[1].sequences == len(one) and rows[2].sequences == 2 * len(one)
    env = ReplayInsertionEnv(recorded, {"task": {"scenario": osm, "level": "high"}})
    ego = next(s for s in sequences if s.recording == copy.name)
    env.start(ego.vehicle, ego.times[0], 0.5)
    for _ in range(5):
        env.step(0)
        others = [env.recorded_index(int(v)) for v in env.sim.vehicles.id[: env.sim.n]]
        assert others and all(recorded[k].track.recording == copy.name for k in others)
    # The CLI refuses two files of one name (a recording is named by its file name).
    (tmp_path / "sub").mkdir()
    twin = tmp_path / "sub" / path.name
    twin.write_text(path.read_text())
    args = ["replay", "--map", osm, "--tracks", str(path), str(twin), "--policy", "wait", "--out", str(tmp_path)]
    assert main(args) == 2
    assert "have one file name" in capsys.readouterr().err


def test_the_clock_waits_at_the_line_then_enters(osm):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": osm, "level": "low"}})
    env.reset(seed=0)
    policy = make_policy("clock:2", env)
    standing_since, entered = None, False
    for _ in range(400):
        action = policy.act()
        active = env.actives[0]
        v, to_line = float(env.sim.vehicles.v[env.row(active)]), env.distance_to_stop_line(active)
        if standing_since is None and v <= 1.5 and 0 <= to_line <= 6.0:
            standing_since = env.sim.time
        if action == OutputState.PERMITTED:  # only from 2 s after it first stood at its line
            assert standing_since is not None and env.sim.time - standing_since >= 2.0 - 1e-9
            entered = True
            break
        assert action == OutputState.NOT_PERMITTED
        # Caution brings the active near its line sooner than Not Permitted's crawl; the clock's choice from there.
        _, _, done, _, _ = env.step(int(OutputState.CAUTION) if to_line > 8.0 else action)
        assert not done
    assert entered and env.sim.time - standing_since < 2.0 + 0.2 + 1e-9
    with pytest.raises(ValueError, match=r"bad policy 'clock:-1'.*allowed: clock:<seconds"):
        make_policy("clock:-1", env)


def test_random_at_a_rate_enters_at_that_rate(osm):
    env = RoundaboutInsertionEnv(config={"task": {"scenario": osm, "level": "low"}})
    env.reset(seed=0)
    policy = make_policy("random:0.25", env, seed=1)
    actions = np.array([policy.act() for _ in range(4000)])
    assert set(np.unique(actions)) == {0, 1} and abs((actions == OutputState.PERMITTED).mean() - 0.25) < 0.03
    with pytest.raises(ValueError, match=r"probability 1.5 is not allowed"):
        make_policy("random:1.5", env)


def test_cli_replay_with_the_baselines(osm, own_episodes, tmp_path):
    """The baselines' rows: constants score chance (balanced accuracy 0.5, kappa 0), the fitted clock and gap
    name what they were fitted on; the census leads the report."""
    path = own_episodes[0]
    other = tmp_path / "second.csv"
    other.write_text(path.read_text())
    args = ["replay", "--map", osm, "--tracks", str(path), str(other), "--policy", "gap:3", "--baselines"]
    assert main([*args, "--aggressiveness", "0.5", "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    data = json.loads((tmp_path / "out" / "replay.json").read_text())
    rows = {r["policy"]: r for r in data["results"]}
    base = data["baselines"]["base_rate"]
    assert set(rows) == {
        "gap:3",
        "permitted",
        "caution",
        "wait",
        f"random:{base:.3f}",
        "clock (median wait of the other recordings)",
        "gap (critical gap fitted on the other recordings)",
        "clearance (gap and clearance fitted on the other recordings)",
    }
    for name in ("permitted", "caution", "wait"):
        assert rows[name]["scores"]["balanced_accuracy"] == 0.5 and rows[name]["scores"]["kappa"] == 0.0
    # On the recorded gap:3 actives' own waits, gap:3 agrees with itself.
    mine = [r for r in rows["gap:3"]["per_sequence"] if r["track_id"] in own_episodes[1]]
    assert mine and Confusion.of(*(sum((r[k] for r in mine), []) for k in ("agent_enters", "human_enters"))).kappa > 0.8  # noqa: RUF017
    fits = data["baselines"]["fits"]
    assert set(fits) == {path.name, other.name} and fits[path.name]["fitted_on"] == [other.name]
    assert fits[path.name]["clearance"]["balanced_accuracy"] > 0.5
    assert all(len(r["arrivals"]) == len(r["clearings"]) == r["frames"] for r in rows["gap:3"]["per_sequence"])
    assert [c["recording"] for c in data["census"]] == [path.name, other.name, "all"]
    report = (tmp_path / "out" / "replay.md").read_text()
    assert report.index("What the recordings hold") < report.index("balanced accuracy")


def test_a_recording_without_a_stop_is_refused_after_its_census(osm, tmp_path, capsys):
    roundabout = make_scenario(osm)
    route = roundabout.route(0, 1)
    t = np.round(np.arange(0.0, 16.0, 0.1), 1)
    rolling = _on_route(roundabout, route, route.stop_s - 30.0 + 6.0 * t, t)  # never under 6 m/s
    path = write_tracks([rolling], tmp_path / "rolling.csv")
    assert main(["replay", "--map", osm, "--tracks", str(path), "--policy", "wait", "--out", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert "| rolling.csv |" in out and "the census above counts the vehicles left out" in err
