"""The paper's labelling interface (section Test on Real Data: users watched the recordings "in a simple interface"
and chose at each frame whether they would enter), and the user profiles made from its labels.

``hwround label`` plays each decision sequence (:mod:`hwround.replay.decisions`) from one yield line, rendered
around the waiting car (drawn green), at the decision rate; the person holds a key (space) down while they would
enter and lets go while they would stay. Every frame's choice goes to a labels file (JSON). Keys: space to enter,
escape to stop early (what was labelled is kept).

Several labels files combine into the paper's three profiles (:func:`profiles`): at each frame a profile enters
when at least 75 %, at least 50 %, or more than 0 % of the people who labelled the frame would.
``hwround replay --labels`` compares a policy with each profile as the paper's Table 4 does.

The interface reads its key presses from an event source (pygame's queue by default), so tests drive it with
scripted key events under ``SDL_VIDEODRIVER=dummy``.
"""

from __future__ import annotations

import json
import time as wallclock
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from hwround.outputs import atomic_write_text, strict_json
from hwround.replay.decisions import DecisionSequence
from hwround.replay.replay import ReplayInsertionEnv

#: The paper's profiles: the share of people who would enter at a frame for the profile to enter, and the
#: aggressiveness of the agent the paper compares each with.
PROFILES = {">=75%": (0.75, -1.0), ">=50%": (0.5, 0.5), ">0%": (1e-9, 1.0)}
#: Metres around the waiting car the interface shows.
VIEW_RADIUS = 30.0
#: Colour of the waiting car.
EGO_COLOR = (40, 200, 60)


def label_sequences(
    env: ReplayInsertionEnv,
    sequences: Sequence[DecisionSequence],
    labeller: str,
    events: Callable[[], Iterable] | None = None,
    speed: float = 1.0,
    size: tuple[int, int] = (720, 720),
    show: bool = True,
    on_sequence: Callable[[dict], object] | None = None,
) -> dict:
    """Play ``sequences`` and record the held key per frame; returns the labels (see :func:`write_labels`).

    Ctrl-C stops as ESC does (what was labelled is kept, nothing is printed as a traceback).

    :param events: returns the pygame events since the last call (default ``pygame.event.get``); a test passes
        scripted ``KEYDOWN`` / ``KEYUP`` events.
    :param speed: playback speed (1: real time; 0: as fast as it draws, for tests).
    :param show: draw into a window (False: draw offscreen only).
    :param on_sequence: called with the labels so far each time a sequence ends (finished or stopped): the
        command writes its file there, so a kill loses at most the sequence being labelled.
    """
    import signal
    import threading

    interrupted = threading.Event()
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set())
    try:
        return _label_loop(env, sequences, labeller, events, speed, size, show, on_sequence, interrupted)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _label_loop(env, sequences, labeller, events, speed, size, show, on_sequence, interrupted) -> dict:
    """:func:`label_sequences`' loop; ``interrupted`` is set by Ctrl-C."""
    import pygame

    from hwround.rendering import TrafficRenderer

    pygame.display.init()
    pygame.font.init()
    screen = pygame.display.set_mode(size) if show else pygame.Surface(size)
    pygame.display.set_caption("hwround label: hold SPACE while you would enter, ESC to stop")
    events = events or pygame.event.get
    font = pygame.font.Font(None, max(18, size[1] // 28))
    period = 1.0 / env.task.policy_frequency
    held, stop = False, False
    out = {"labeller": labeller, "sequences": []}
    for n, seq in enumerate(sequences):
        env.start(seq.vehicle, seq.times[0], 0.0)
        ego_row = env.row(env.actives[0])
        center = env.sim.view.xy[ego_row]
        renderer = TrafficRenderer(env.roundabout, size, scale=min(size) / (2 * VIEW_RADIUS), center=center)
        choices: list[bool] = []
        for k in range(len(seq.times)):
            shown = wallclock.monotonic()
            colors = np.tile(np.array([[90, 140, 230]]), (env.sim.n, 1))
            colors[env.row(env.actives[0])] = EGO_COLOR
            frame = renderer.render_traffic(env.sim, colors)
            surface = pygame.surfarray.make_surface(np.transpose(frame, (1, 0, 2)))
            state = "ENTER" if held else "stay"
            text = f"sequence {n + 1}/{len(sequences)}  frame {k + 1}/{len(seq.times)}  your choice: {state}"
            surface.blit(font.render(text, True, (255, 255, 255)), (8, 8))
            screen.blit(surface, (0, 0))
            if show:
                pygame.display.flip()
            if speed > 0:
                wallclock.sleep(max(0.0, period / speed - (wallclock.monotonic() - shown)))
            for event in events():
                if event.type == pygame.KEYDOWN and event.key == pygame.K_SPACE:
                    held = True
                elif event.type == pygame.KEYUP and event.key == pygame.K_SPACE:
                    held = False
                elif (event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE) or event.type == pygame.QUIT:
                    stop = True
            if interrupted.is_set():
                stop = True
            if stop:
                break
            choices.append(held)
            env.step(1)
        out["sequences"].append(
            {
                "recording": seq.recording,
                "track_id": seq.track_id,
                "entry": seq.entry,
                "times": [round(t, 3) for t in seq.times[: len(choices)]],
                "enter": choices,
            }
        )
        held = False
        if on_sequence is not None:
            on_sequence(out)
        if stop or interrupted.is_set():
            break
    if show:
        pygame.display.quit()
    return out


def write_labels(labels: dict, path: str | Path, meta: dict | None = None) -> Path:
    """Write one person's labels: ``{"labeller", "sequences": [{"recording", "track_id", "entry", "times",
    "enter"}], ...}`` (a sequence is named by its recording's file name and its track id)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, strict_json({**(meta or {}), **labels}))
    return path


def check_labels_match(
    labels: Sequence[dict], paths: Sequence[str | Path], map_path: str, recordings: Sequence[str]
) -> None:
    """Refuse labels made on another map or other recordings than the replay's: a labels file records its
    ``map`` and its sequences' ``recording`` (track file names); labels that match nothing would compare with
    nothing, silently.

    :raises ValueError: naming the file and what differs.
    """
    for data, path in zip(labels, paths):
        made_on = data.get("map")
        if made_on is not None and Path(str(made_on)).name != Path(map_path).name:
            raise ValueError(f"{path} labels recordings of the map {made_on}, not of --map {map_path}")
        named = {str(seq.get("recording", "")) for seq in data["sequences"]} - {""}
        if named and not named & set(recordings):
            raise ValueError(
                f"{path} labels the recordings {sorted(named)}, none of which is among --tracks "
                f"({', '.join(recordings)})"
            )


def load_labels(paths: Sequence[str | Path]) -> list[dict]:
    """Labels files, checked: each has a labeller and sequences of equally long times and choices."""
    out = []
    for path in paths:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"labels file not found: {path}")
        try:
            data = json.loads(path.read_text())
            for seq in data["sequences"]:
                if len(seq["times"]) != len(seq["enter"]):
                    raise ValueError("times and enter differ in length")
            data["labeller"]
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{path} is not a labels file of hwround label ({err})") from None
        out.append(data)
    return out


def profiles(labels: Sequence[dict]) -> dict[str, dict[tuple[str, int, float], bool]]:
    """The paper's three profiles from several people's labels, by name: (recording, track id, frame time) ->
    enter, where at least 75 % / at least 50 % / more than 0 % of the people who labelled that frame would enter.
    A labels file of an earlier version names no recording: its sequences count as recording ``""``."""
    votes: dict[tuple[str, int, float], list[bool]] = {}
    for data in labels:
        for seq in data["sequences"]:
            name = str(seq.get("recording", ""))
            for t, enter in zip(seq["times"], seq["enter"]):
                votes.setdefault((name, int(seq["track_id"]), round(float(t), 3)), []).append(bool(enter))
    return {
        name: {key: float(np.mean(v)) >= share - 1e-12 for key, v in votes.items()}
        for name, (share, _) in PROFILES.items()
    }


def with_profile(
    sequences: Sequence[DecisionSequence], profile: dict[tuple[str, int, float], bool]
) -> list[DecisionSequence]:
    """The sequences with a profile's choices as the reference, cut to their frames that were labelled (a
    sequence nobody labelled is left out). Labels that name no recording are read as the sequence's own."""
    out = []
    for seq in sequences:
        keys = []
        for t in seq.times:
            key = (seq.recording, seq.track_id, round(t, 3))
            keys.append(key if key in profile else ("", seq.track_id, round(t, 3)))
        n = next((k for k, key in enumerate(keys) if key not in profile), len(keys))
        if n:
            out.append(replace(seq, times=seq.times[:n], human_enters=tuple(profile[key] for key in keys[:n])))
    return out


def labeller_agreement(labels: Sequence[dict]) -> list[dict]:
    """Every pair of labellers on the frames both labelled: frames, the share they agree on, and Cohen's kappa
    (agreement beyond what their enter rates give by chance; :class:`~hwround.replay.agreement.Confusion`)."""
    from hwround.replay.agreement import Confusion

    choices = []
    for data in labels:
        frames = {}
        for seq in data["sequences"]:
            name = str(seq.get("recording", ""))
            for t, enter in zip(seq["times"], seq["enter"]):
                frames[(name, int(seq["track_id"]), round(float(t), 3))] = bool(enter)
        choices.append((str(data["labeller"]), frames))
    rows = []
    for i, (a, first) in enumerate(choices):
        for b, second in choices[i + 1 :]:
            common = sorted(first.keys() & second.keys())
            c = Confusion.of([first[k] for k in common], [second[k] for k in common])
            rows.append({"labellers": [a, b], "frames": len(common), "agreement": c.accuracy, "kappa": c.kappa})
    return rows
