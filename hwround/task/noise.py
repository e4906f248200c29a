"""Named noise levels (``configs/noise.yaml``) as task settings (paper, section Perception-noise Injection).

A noise spec is a preset's name, optionally scaled: ``camera`` (the evaluation level), ``camera@0.5`` (every
sigma halved), ``camera@0`` (noise off). :func:`noise_task` turns a spec into the
:class:`~hwround.config.schema.TaskConfig` overrides of the perception noise (on the passives as perceived) and
the Bezier path noise (on the active's path), so an evaluation, a video or a training stage runs at that noise.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from hwround.config import CONFIG_DIR, load_yaml
from hwround.config.schema import NoiseLevel, NoisePresets
from hwround.config.validation import from_mapping

#: Separates a preset's name from its scale in a noise spec.
SCALE_MARK = "@"


@cache
def noise_presets() -> NoisePresets:
    """The shipped noise presets (``configs/noise.yaml``), validated."""
    path = CONFIG_DIR / "noise.yaml"
    return from_mapping(NoisePresets, load_yaml(path), source=str(path))


def noise_preset(name: str) -> NoiseLevel:
    """The preset ``name``; ValueError naming the presets otherwise."""
    presets = noise_presets().presets
    if name not in presets:
        raise ValueError(f"noise preset {name!r} is not allowed; allowed: {sorted(presets)}")
    return presets[name]


def parse_noise(spec: str) -> tuple[str, float]:
    """``"camera@0.5"`` -> ``("camera", 0.5)``; ``"camera"`` -> ``("camera", 1.0)``."""
    name, mark, scale_text = spec.partition(SCALE_MARK)
    noise_preset(name)
    if not mark:
        return name, 1.0
    if not scale_text.strip():  # "camera@": a scale was meant and left out
        raise ValueError(f"noise {spec!r} is not allowed; allowed: {name} or {name}{SCALE_MARK}SCALE, SCALE in [0, 10]")
    try:
        scale = float(scale_text)
    except ValueError:
        scale = -1.0
    if not (0.0 <= scale <= 10.0):  # NaN fails too
        raise ValueError(f"noise scale {scale_text!r} in {spec!r} is not allowed; allowed: a number in [0, 10]")
    return name, scale


def noise_task(spec: str | None, scale: float | None = None) -> dict[str, Any]:
    """The task overrides that put the noise ``spec`` (times ``scale``, if given) on; ``{}`` for ``None``.

    Scale 0 turns both noises off (the clean task), so a sweep from 0 starts at the unperturbed env.
    """
    if spec is None:
        return {}
    name, spec_scale = parse_noise(spec)
    level = noise_preset(name)
    k = spec_scale * (1.0 if scale is None else scale)
    on = k > 0.0
    return {
        "perception_noise": {
            "enabled": on,
            "position_sigma": level.position_sigma * k,
            "size_sigma": level.size_sigma * k,
            "heading_sigma": level.heading_sigma * k,
        },
        "path_noise": {"enabled": on, "control_sigma": level.path_sigma * k},
    }
