"""Recorded traffic: INTERACTION-format tracks, their replay as passives, and the human decision test (paper,
section Test on Real Data)."""

from hwround.replay.decisions import DecisionSequence, ReplayResult, decision_sequences, replay_decisions
from hwround.replay.replay import RecordedVehicle, ReplayInsertionEnv, TrackRecorder, match_tracks, record_tracks
from hwround.replay.tracks import Track, load_tracks, write_tracks

__all__ = [
    "DecisionSequence",
    "RecordedVehicle",
    "ReplayInsertionEnv",
    "ReplayResult",
    "Track",
    "TrackRecorder",
    "decision_sequences",
    "load_tracks",
    "match_tracks",
    "record_tracks",
    "replay_decisions",
    "write_tracks",
]
