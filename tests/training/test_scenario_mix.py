"""Training on several roundabouts at once, real maps named by ``interaction:<map>``, and a scenario's own driver
style (a calibrated one): what the learners and the passives get, and what is refused."""

from dataclasses import replace

import pytest
import yaml

from hwround.config import CONFIG_DIR, ConfigError, load_scenario_config
from hwround.config.schema import DriverConfig
from hwround.scenarios import make_scenario
from hwround.traffic.simulator import TrafficSimulator
from hwround.traffic.style import scenario_drivers
from hwround.training import load_train_config
from hwround.training.envs import make_training_env


def test_a_scenario_style_replaces_only_the_keys_it_names():
    base = DriverConfig(aggressiveness=(0.5, 0.5), critical_gap=(5.0, 3.0))
    scenario = replace(load_scenario_config("train"), drivers={"critical_gap": (4.0, 2.5), "max_braking": 7.0})
    drivers = scenario_drivers(scenario, base)
    assert drivers.critical_gap == (4.0, 2.5) and drivers.max_braking == 7.0
    assert drivers.aggressiveness == (0.5, 0.5)  # the task's own keys stay
    assert scenario_drivers(load_scenario_config("train"), base) is base


def test_the_passives_of_a_styled_scenario_drive_its_style(tmp_path):
    data = yaml.safe_load((CONFIG_DIR / "scenarios" / "train.yaml").read_text())
    data.update(name="styled", drivers={"critical_gap": [4.0, 2.5]})
    (tmp_path / "styled.yaml").write_text(yaml.safe_dump(data))
    sim = TrafficSimulator(make_scenario(tmp_path / "styled.yaml"), "low", DriverConfig(min_gap=(3.0, 2.0)))
    assert sim.drivers.critical_gap == (4.0, 2.5) and sim.drivers.min_gap == (3.0, 2.0)


@pytest.mark.parametrize(
    "style, key",
    [({"critical_gap": [40.0, 3.0]}, "drivers.critical_gap[0]"), ({"critcal_gap": [4.0, 3.0]}, "drivers.critcal_gap")],
)
def test_a_bad_scenario_style_is_refused_by_its_key(tmp_path, style, key):
    data = yaml.safe_load((CONFIG_DIR / "scenarios" / "train.yaml").read_text())
    data.update(name="styled", drivers=style)
    (tmp_path / "styled.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_scenario_config(tmp_path / "styled.yaml")
    assert err.value.key == key


@pytest.fixture()
def dataset(tmp_path, monkeypatch):
    """A folder in INTERACTION's layout holding one map: train exported as lanelet2."""
    pytest.importorskip("lanelet2")
    from hwround.scenarios.lanelet import export_lanelet_map

    (tmp_path / "maps").mkdir()
    export_lanelet_map(make_scenario("train"), tmp_path / "maps" / "DR_XYZ_Roundabout_TR.osm")
    monkeypatch.setenv("HWROUND_INTERACTION", str(tmp_path))
    return tmp_path


@pytest.mark.maps
def test_an_interaction_map_is_named_by_its_stem_or_code(dataset, tmp_path):
    by_code = load_scenario_config("interaction:TR")
    assert by_code.map == str(dataset / "maps" / "DR_XYZ_Roundabout_TR.osm")
    assert load_scenario_config("interaction:DR_XYZ_Roundabout_TR").map == by_code.map
    (tmp_path / "mine.yaml").write_text(
        yaml.safe_dump(
            {"name": "mine", "map": "interaction:TR", "levels": {"low": {"max_vehicles": 2, "arrival_rate": 300.0}}}
        )
    )
    assert load_scenario_config(tmp_path / "mine.yaml").map == by_code.map
    with pytest.raises(ConfigError, match="DR_XYZ_Roundabout_TR"):
        load_scenario_config("interaction:QQ")


def test_an_interaction_map_without_the_dataset_names_the_variable(monkeypatch):
    monkeypatch.delenv("HWROUND_INTERACTION", raising=False)
    with pytest.raises(ConfigError, match=r"\$HWROUND_INTERACTION"):
        load_scenario_config("interaction:SR")


def test_learners_draw_every_scenario_of_the_mix():
    env = make_training_env({"scenario": "train"}, ["low"], scenario_mix=["campus"])
    seen = set()
    env.reset(seed=3)
    for _ in range(8 * 20):  # a draw every 20 episodes
        seen.add(env.unwrapped.task.scenario)
        env.reset()
        if len(seen) == 2:
            break
    assert seen == {"train", "campus"}
    assert env.unwrapped.roundabout.name in ("train", "campus")


def test_a_mix_of_unknown_or_level_less_scenarios_is_refused(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text(yaml.safe_dump({"name": "mixed", "scenario_mix": ["nowhere"]}))
    with pytest.raises(ConfigError) as err:
        load_train_config(path)
    assert err.value.key == "scenario_mix" and err.value.value == "nowhere"
    data = yaml.safe_load((CONFIG_DIR / "scenarios" / "train.yaml").read_text())
    data.update(name="one_level", levels={"busy": data["levels"]["high"]})
    (tmp_path / "one_level.yaml").write_text(yaml.safe_dump(data))
    path.write_text(yaml.safe_dump({"name": "mixed", "scenario_mix": [str(tmp_path / "one_level.yaml")]}))
    with pytest.raises(ConfigError, match="levels"):
        load_train_config(path)
