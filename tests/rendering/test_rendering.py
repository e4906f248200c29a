"""Offscreen frames show the road, the yield lines and each vehicle where it is, in its colour."""

import numpy as np

from hwround.config import TrafficLevelConfig
from hwround.rendering import TrafficRenderer, aggressiveness_color, save_png
from hwround.rendering.renderer import ASPHALT, GRASS, MARKING
from hwround.traffic import TrafficSimulator


def test_aggressiveness_colours():
    c = aggressiveness_color(np.array([0.0, 1.0, 2.0]))
    assert c[0].tolist() == [40, 110, 230] and c[1].tolist() == [150, 40, 190] and c[2].tolist() == c[1].tolist()


def test_frame_is_not_blank_and_shows_the_road(train):
    renderer = TrafficRenderer(train, (400, 400))
    frame = renderer.render(np.empty((0, 2)), np.empty((0, 2)), np.empty(0), np.empty(0), np.empty((0, 3)))
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    colours = {tuple(c) for c in frame.reshape(-1, 3)[::7]}
    assert {GRASS, ASPHALT, MARKING} <= colours
    # The yield line's centre is painted white.
    for stop in train.stop_lines:
        col, row = renderer.world_to_pixel(stop.center)[0]
        patch = frame[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3)
        assert any(tuple(p) == MARKING for p in patch)


def test_vehicle_pixels_appear_where_the_vehicle_is(train, tmp_path):
    sim = TrafficSimulator(
        train, TrafficLevelConfig(max_vehicles=4, arrival_rate=1.0), seed=0, arrival_rates=np.zeros(train.n_legs)
    )
    timid = sim.add_vehicle(0, 30.0, 0.0, aggressiveness=0.0)
    bold = sim.add_vehicle(train.route(1, 2).index, 60.0, 0.0, aggressiveness=1.0)
    renderer = TrafficRenderer(train, (600, 600))
    frame = renderer.render_traffic(sim)
    for vid, colour in ((timid, aggressiveness_color(np.array(0.0))), (bold, aggressiveness_color(np.array(1.0)))):
        row_index = sim.row_of(vid)
        col, row = renderer.world_to_pixel(sim.view.xy[row_index])[0]
        assert frame[row, col].tolist() == colour.tolist()
        # One vehicle length ahead along its heading, there is no vehicle colour any more.
        ahead = sim.view.xy[row_index] + sim.view.cos_sin[row_index] * (sim.vehicles.length[row_index] + 1.0)
        c2, r2 = renderer.world_to_pixel(ahead)[0]
        assert frame[r2, c2].tolist() != colour.tolist()
    path = tmp_path / "frame.png"
    save_png(frame, path)
    assert path.stat().st_size > 1000


def test_highway_env_viewer_draws_the_network(train):
    import pygame
    from highway_env.road.graphics import RoadGraphics, WorldSurface
    from highway_env.road.road import Road

    surface = WorldSurface((300, 300), 0, pygame.Surface((300, 300)))
    surface.scaling = 3.0
    surface.origin = np.array([-50.0, -50.0])
    RoadGraphics.display(Road(network=train.road_network()), surface)
    frame = pygame.surfarray.array3d(surface)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) >= 2  # highway-env's lane markings on its grey
