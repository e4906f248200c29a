"""``make demo``: simulate traffic on the training roundabout, print its figures, write a picture of it and a
video of one episode of the shipped agent."""

from __future__ import annotations

from pathlib import Path

from hwround.config.loader import load_experiment
from hwround.config.shipped import resolve_model
from hwround.rendering import TrafficRenderer, save_png
from hwround.reporting import capacity_table, figures_table
from hwround.scenarios import describe_roundabout, make_scenario
from hwround.traffic.metrics import capacity_curve, simulate_experiment

#: The demo's agent, package data (``hwround/models/``) so that the demo drives it from a wheel too: D-A3C trained
#: from scratch, which beats the anchored imitation agent on Table 1's protocol (studies/rule_comparison/README.md:
#: table1_train_scratch against table1_train_anchored).
SHIPPED_MODEL = "train_da3c_scratch"
#: The circulating demands (veh/h) of the demo's short entry-capacity curve, each measured for the config's
#: ``duration``.
CAPACITY_DEMANDS = (0.0, 400.0, 800.0, 1200.0)


def demo_policy() -> str:
    """The policy of the demo's video: the shipped agent (``$HWROUND_MODELS`` may hold another of its name)."""
    return str(resolve_model(SHIPPED_MODEL))


def run_demo(config_path: str | Path | None, out_dir: str | Path) -> Path:
    """Run the demo described by ``config_path`` (an experiment YAML); returns the PNG written."""
    cfg = load_experiment(config_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    roundabout = make_scenario(cfg.scenario, cfg.seed)
    print(describe_roundabout(roundabout))
    print(f"simulating {cfg.duration:.0f} s of traffic (after {cfg.warmup:.0f} s warm-up) at every level ...")
    results = []
    picture = None
    for level in roundabout.levels:
        sim, fig, wall = simulate_experiment(roundabout, cfg, level)
        results.append((roundabout.name, level, fig))
        print(f"  {level}: {(cfg.warmup + cfg.duration) / wall:.0f} simulated s per wall-clock s")
        if level == cfg.level:
            picture = out / f"demo_{roundabout.name}_{level}.png"
            save_png(TrafficRenderer(roundabout).render_traffic(sim), picture)
    print()
    print(figures_table(results))
    print()
    print(f"entry capacity of leg 0 (saturated) against circulating flow, {cfg.duration:.0f} s per demand:")
    points = capacity_curve(
        roundabout,
        list(CAPACITY_DEMANDS),
        duration=cfg.duration,
        warmup=cfg.warmup,
        seed=cfg.seed,
        drivers=cfg.drivers,
        simulation=cfg.simulation,
    )
    print(capacity_table(points))
    print()
    assert picture is not None, f"the demo's level {cfg.level} is one of the roundabout's {roundabout.levels}"
    print(f"picture of the {cfg.level} level after {cfg.warmup + cfg.duration:.0f} s: {picture}")
    from hwround.evaluation.videos import record_episodes

    policy = demo_policy()
    video = record_episodes(policy, cfg.scenario, cfg.level, episodes=1, seed=cfg.seed, out=out, layers=True)[0]
    print(
        f"video of one episode ({Path(policy).name}, outcome {video['outcome']}, {video['seconds']:.1f} s): "
        f"{video['paths'][0]}"
    )
    return picture
