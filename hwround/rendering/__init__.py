"""Offscreen rendering of roundabouts and traffic."""

from hwround.rendering.renderer import TrafficRenderer, aggressiveness_color, save_png

__all__ = ["TrafficRenderer", "aggressiveness_color", "save_png"]
