"""Shipped models are found by one function (``hwround.config.shipped``), from a checkout or a wheel."""

from pathlib import Path

import pytest

from hwround.config.schema import LearnedDriverConfig
from hwround.config.shipped import MODELS_VARIABLE, PACKAGE_MODELS, checkout_models, find_model, resolve_model

ROOT = Path(__file__).resolve().parents[2]


def test_a_path_wins_then_its_file_name_is_looked_up_in_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.zip").write_bytes(b"x")
    assert find_model("mine.zip") == Path("mine.zip")  # a file at the path, as given
    # The repository's models/ from the checkout; the package's own models (the defaults' ones) last.
    assert checkout_models() == ROOT / "models"
    assert find_model("models/noised_da3c_scratch.zip") == ROOT / "models" / "noised_da3c_scratch.zip"
    assert find_model("noised_da3c_scratch") == ROOT / "models" / "noised_da3c_scratch.zip"
    assert find_model("models/passives_learned.zip") == PACKAGE_MODELS / "passives_learned.zip"
    assert find_model("models/train_da3c_scratch.zip") == PACKAGE_MODELS / "train_da3c_scratch.zip"
    # $HWROUND_MODELS comes first.
    extra = tmp_path / "extra"
    extra.mkdir()
    (extra / "train_da3c_scratch.zip").write_bytes(b"y")
    monkeypatch.setenv(MODELS_VARIABLE, str(extra))
    assert find_model("models/train_da3c_scratch.zip") == extra / "train_da3c_scratch.zip"
    assert find_model(tmp_path / "absent" / "passives_learned.zip") is None  # an absolute path is only itself
    with pytest.raises(FileNotFoundError, match=r"no model 'nope.zip': not a file, nor a model in .*extra.*shipped: "):
        resolve_model("nope.zip")


def test_the_learned_drivers_default_is_a_shipped_name_the_package_carries():
    assert LearnedDriverConfig().model == "passives_learned"
    assert resolve_model(LearnedDriverConfig().model) == PACKAGE_MODELS / "passives_learned.zip"
    assert (PACKAGE_MODELS / "passives_learned.json").is_file()  # with its card


def test_passives_specs_accept_shipped_models_and_name_them_when_refusing():
    from hwround.traffic.drivers.learned import check_passives_spec, trained_accelerations

    for spec in ("rule", "passives_learned", "models/passives_learned.zip"):
        assert check_passives_spec(spec) == spec
    assert trained_accelerations("models/passives_learned.zip") == (1.0, 0.0, -2.0)  # read from its card
    with pytest.raises(ValueError, match=r"'missing.zip' is not allowed; allowed: rule, or a learned-driver model .*"):
        check_passives_spec("missing.zip")
