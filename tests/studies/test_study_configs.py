"""Every study's training configs (``studies/<study>/configs/*.yaml``) are valid configs of the library, each named as
its file, and the library ships none of a study's (one place per config)."""

from pathlib import Path

import pytest

from hwround.config import CONFIG_DIR
from hwround.training.run import load_train_config
from studies import ROOT, study_config

CONFIGS = sorted((ROOT / "studies").glob("*/configs/*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: f"{p.parent.parent.name}/{p.stem}")
def test_a_study_config_loads_and_is_named_as_its_file(path: Path):
    if path.parent.parent.name == "real_drivers":
        pytest.skip("the real-drivers configs name INTERACTION maps ($HWROUND_INTERACTION)")
    assert load_train_config(path).name == path.stem


def test_the_library_ships_no_study_config_and_a_study_finds_its_own():
    shipped = {p.stem for p in (CONFIG_DIR / "train").glob("*.yaml")}
    assert not shipped & {p.stem for p in CONFIGS}
    assert study_config("training_from_scratch", "scratch_da3c_no_aux") == (
        "studies/training_from_scratch/configs/scratch_da3c_no_aux.yaml"
    )
    assert study_config("training_from_scratch", "scratch_da3c") == "scratch_da3c"  # the library's
