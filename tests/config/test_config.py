"""Every config error path fails before anything runs, naming file, key, bad value and what is allowed."""

from pathlib import Path

import pytest

from hwround.config import (
    ConfigError,
    DriverConfig,
    ScenarioConfig,
    from_mapping,
    load_experiment,
    load_scenario_config,
    scenario_names,
    to_mapping,
)
from hwround.config.schema import RingConfig, SimulationConfig


def write(tmp_path: Path, text: str, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_scenarios_load():
    assert {"train", "campus", "random"} <= set(scenario_names())
    train = load_scenario_config("train")
    assert [lvl.max_vehicles for lvl in train.levels.values()] == [4, 6, 8]
    campus = load_scenario_config("campus")
    assert [lvl.max_vehicles for lvl in campus.levels.values()] == [10, 15, 20]
    assert campus.ring.shape == "stadium" and len(campus.entries) == 5


def test_round_trip_is_identity():
    cfg = load_scenario_config("campus")
    assert from_mapping(ScenarioConfig, to_mapping(cfg)) == cfg


def test_unknown_key_names_file_key_and_allowed(tmp_path):
    path = write(tmp_path, "scenario: train\nlevle: high\n")
    with pytest.raises(ConfigError) as err:
        load_experiment(path)
    msg = str(err.value)
    assert str(path) in msg and "'levle'" in msg and "'high'" in msg and "level" in msg


def test_wrong_type(tmp_path):
    path = write(tmp_path, "seed: three\n")
    with pytest.raises(ConfigError, match=r"'seed' = 'three'.*an integer >= 0"):
        load_experiment(path)


def test_bool_is_not_a_number():
    with pytest.raises(ConfigError, match="idm_delta"):
        from_mapping(DriverConfig, {"idm_delta": True})


def test_out_of_range_nested_key(tmp_path):
    path = write(tmp_path, "drivers:\n  time_headway: [1.8, -0.5]\n")
    with pytest.raises(ConfigError) as err:
        load_experiment(path)
    assert err.value.key == "drivers.time_headway[1]" and err.value.value == -0.5
    assert "> 0.1" in err.value.allowed and str(path) in str(err.value)


def test_pair_must_have_two_values():
    with pytest.raises(ConfigError, match=r"'min_gap' = \[1.0, 2.0, 3.0\].*exactly 2"):
        from_mapping(DriverConfig, {"min_gap": [1.0, 2.0, 3.0]})


def test_reversed_range_rejected():
    with pytest.raises(ConfigError, match="target_speed"):
        from_mapping(DriverConfig, {"target_speed": [12.0, 8.0]})


def test_literal_choices():
    with pytest.raises(ConfigError, match=r"'ring.shape' = 'square'.*'circle', 'stadium'"):
        from_mapping(
            ScenarioConfig,
            {
                "name": "x",
                "levels": {"a": {"max_vehicles": 1, "arrival_rate": 1.0}},
                "ring": {"shape": "square", "inscribed_diameter": 30.0, "circulatory_width": 6.0},
            },
        )


def test_missing_required_key():
    with pytest.raises(ConfigError, match=r"'ring.inscribed_diameter' = '<missing>'"):
        from_mapping(RingConfig, {"shape": "circle", "circulatory_width": 6.0}, prefix="ring")


def test_cross_field_checks():
    with pytest.raises(ConfigError, match="straight_length"):
        from_mapping(RingConfig, {"shape": "stadium", "inscribed_diameter": 30.0, "circulatory_width": 6.0})
    with pytest.raises(ConfigError, match="circulatory_width"):
        from_mapping(RingConfig, {"shape": "circle", "inscribed_diameter": 12.0, "circulatory_width": 7.0})
    with pytest.raises(ConfigError, match="3 to 6 entries"):
        from_mapping(
            ScenarioConfig,
            {
                "name": "x",
                "levels": {"a": {"max_vehicles": 1, "arrival_rate": 1.0}},
                "ring": {"shape": "circle", "inscribed_diameter": 30.0, "circulatory_width": 6.0},
            },
        )


def test_bad_level_and_scenario_names(tmp_path):
    with pytest.raises(ConfigError, match=r"'level' = 'rush'.*'low', 'medium', 'high'"):
        load_experiment(level="rush")
    with pytest.raises(ConfigError, match=r"'scenario' = 'mars'"):
        load_experiment(scenario="mars")


def test_invalid_yaml_and_non_mapping(tmp_path):
    with pytest.raises(ConfigError, match="valid YAML"):
        load_experiment(write(tmp_path, "seed: [1, 2\n"))
    with pytest.raises(ConfigError, match="a mapping"):
        load_experiment(write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(FileNotFoundError, match=r"nothere.yaml"):
        load_experiment(tmp_path / "nothere.yaml")


def test_scenario_file_errors_name_the_file(tmp_path):
    text = Path(load_scenario_config.__globals__["CONFIG_DIR"], "scenarios", "train.yaml").read_text()
    path = write(tmp_path, text.replace("inscribed_diameter: 36.0", "inscribed_diameter: -36.0"), "bad.yaml")
    with pytest.raises(ConfigError) as err:
        load_scenario_config(path)
    assert err.value.source == str(path) and err.value.key == "ring.inscribed_diameter"


def test_defaults_live_in_the_schema():
    assert load_experiment().simulation == SimulationConfig()
    assert SimulationConfig().frequency == 15.0


def test_dotted_overrides_merge_over_a_config_and_are_checked_by_the_schema():
    from hwround.config.validation import parse_override, with_overrides
    from hwround.training.run import load_train_config

    assert parse_override("algorithm.hold=[1, 8]") == {"algorithm": {"hold": [1, 8]}}
    assert parse_override("init_from=null") == {"init_from": None}
    merged = with_overrides({"algorithm": {"name": "da3c", "gamma": 0.9}}, ["algorithm.gamma=0.5", "seed=3"])
    assert merged == {"algorithm": {"name": "da3c", "gamma": 0.5}, "seed": 3}
    cfg = load_train_config("scratch_da3c", ["algorithm.ent_coef=0.03", "name=probe", "algorithm.hold=[2, 4]"])
    assert cfg.algorithm.ent_coef == 0.03 and cfg.name == "probe" and tuple(cfg.algorithm.hold) == (2, 4)
    assert cfg.algorithm.gae_lambda == load_train_config("scratch_da3c").algorithm.gae_lambda  # the rest as the file
    with pytest.raises(ConfigError, match=r"with --set algorithm.ent_coef=-1.*'algorithm.ent_coef' = -1.0"):
        load_train_config("scratch_da3c", ["algorithm.ent_coef=-1"])
    with pytest.raises(ConfigError, match=r"'algorithm.bogus'"):
        load_train_config("scratch_da3c", ["algorithm.bogus=1"])
    for bad in ("nokey", "a..b=1", "=3"):
        with pytest.raises(ValueError, match="KEY=VALUE"):
            parse_override(bad)


def test_the_config_reference_in_docs_is_current():
    from pathlib import Path

    from hwround.config.reference import reference

    page = Path(__file__).resolve().parents[2] / "docs" / "config_reference.md"
    assert page.read_text() == reference(), "regenerate: python -m hwround.config.reference > docs/config_reference.md"
