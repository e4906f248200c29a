"""Observation layers as a list in the config: a new layer is a drawing function and one registration."""

import numpy as np
import pytest

from hwround.envs import RoundaboutInsertionEnv
from hwround.task.layers import LAYERS, DynamicLayer, StaticLayer, register_layer, resolve_layers
from hwround.task.observation import layers_to_rgb

PAPER = ["navigable", "path", "obstacles", "stop_line"]


def make_env(layers):
    return RoundaboutInsertionEnv(
        config={"task": {"scenario": "train", "level": "high", "observation": {"layers": layers}}}
    )


@pytest.fixture
def ring_layer():
    def draw_ring(canvas, scene, config):  # the ring's lanes only
        for lane in scene.roundabout.lanes:
            if lane.kind == "ring":
                canvas.band(lane.centerline()[0], lane.width)

    register_layer(StaticLayer("ring", (60, 60, 230), per_episode=False, draw=draw_ring))
    yield
    LAYERS.unregister("ring")


def test_a_new_static_layer_in_a_few_lines(ring_layer):
    paper = make_env(PAPER)
    more = make_env([*PAPER, "ring"])
    assert more.observation_space["image"].shape == (5 * 4, 84, 84)
    first, _ = paper.reset(seed=0, options={"entry": 0})
    obs, _ = more.reset(seed=0, options={"entry": 0})
    while not more.has_entered(more.actives[0]):  # Caution up to the ring (the seed's episode gets there)
        first, *_ = paper.step(2)
        obs, *_ = more.step(2)
    newest = obs["image"][-5:]
    np.testing.assert_array_equal(newest[:4], first["image"][-4:])  # the paper's layers are untouched
    ring, navigable = newest[4] > 0, newest[0] > 0
    assert 0 < ring.sum() < navigable.sum() and navigable[ring].all()  # part of the navigable space
    assert layers_to_rgb(newest, more.observer.view.layers).shape == (84, 5 * 84, 3)


def test_layers_in_any_order_and_a_dynamic_layer_alone():
    env = make_env(["obstacles"])
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (4, 84, 84)
    row = env.row(env.actives[0])
    assert obs["image"][-1][42, 42] == 255  # the active itself is an obstacle at the centre
    assert row is not None and isinstance(LAYERS["obstacles"], DynamicLayer)
    swapped = make_env(["stop_line", "navigable", "path", "obstacles"])
    paper = make_env(PAPER)
    a, _ = swapped.reset(seed=3)
    b, _ = paper.reset(seed=3)
    np.testing.assert_array_equal(a["image"][-4:][[1, 2, 3, 0]], b["image"][-4:])


@pytest.mark.parametrize(
    "layers, message",
    [
        (
            ["navigable", "speed"],
            r"observation layer 'speed' is not registered \(task.observation.layers\); allowed: navigable, path",
        ),
        (["path", "path"], "observation layer 'path' is listed twice"),
        ([], "task.observation.layers is empty"),
    ],
)
def test_bad_layer_lists_are_refused_by_name(layers, message):
    with pytest.raises(ValueError, match=message):
        resolve_layers(layers)
