"""The wheel works outside the repository: configs ship as package data, ``hwround`` runs from any folder.

The wheel is built from this checkout and installed, without its dependencies, into a fresh virtual environment
that borrows this environment's third-party packages (numpy, torch, highway-env, ...) through a ``.pth`` file,
so the test needs no network. The project's own editable install is not borrowed: a ``.pth`` line only adds
a folder to ``sys.path``; the editable-install hooks in that folder are not run.
"""

import shutil
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest

pytestmark = pytest.mark.wheel

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("wheel")
    # Built from a copy: setuptools writes build/ and *.egg-info into the source folder.
    source = base / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__"))
    dist = base / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist), str(source)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = dist.glob("hwround-*.whl")
    env_dir = base / "fresh"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site_dir = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    (site_dir / "borrowed_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            "--target",
            str(site_dir),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    elsewhere = base / "elsewhere"
    elsewhere.mkdir()
    return python, elsewhere


def _run(installed, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    python, cwd = installed
    return subprocess.run([str(python), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_the_installed_package_is_not_the_checkout(installed):
    result = _run(installed, "-c", "import hwround; print(hwround.__file__)")
    assert result.returncode == 0, result.stderr
    assert not Path(result.stdout.strip()).is_relative_to(ROOT)


def test_scenarios_and_configs_are_found(installed):
    result = _run(installed, "-m", "hwround", "scenarios")
    assert result.returncode == 0, result.stderr
    assert all(name in result.stdout for name in ("train:", "campus:", "random:"))


def test_an_env_runs_from_another_folder(installed):
    code = (
        "import gymnasium as gym, hwround\n"
        "env = gym.make('hwround/RoundaboutInsertion-campus-v0', config={'task': {'level': 'low', 'warmup': 2.0}})\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(env.unwrapped.task.scenario, obs['image'].shape)\n"
    )
    result = _run(installed, "-c", code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "campus (16, 84, 84)"


def test_the_learned_drivers_default_model_ships_in_the_wheel(installed):
    # The learned passives' default names a shipped model: from a wheel it is the package's own copy, and
    # traffic of learned passives runs outside the checkout.
    code = (
        "from hwround.config.schema import LearnedDriverConfig\n"
        "from hwround.config.shipped import resolve_model, checkout_models\n"
        "from hwround.scenarios import make_scenario\n"
        "from hwround.traffic.drivers.learned import learned_drivers\n"
        "from hwround.traffic.metrics import simulate_figures\n"
        "path = resolve_model(LearnedDriverConfig().model)\n"
        "drivers = learned_drivers(LearnedDriverConfig().model)\n"
        "figures = simulate_figures(make_scenario('train'), 'low', 30.0, 0, drivers=drivers)\n"
        "print(checkout_models(), path.parent.parent.name, path.name, figures.collisions)\n"
    )
    result = _run(installed, "-c", code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["None", "hwround", "passives_learned.zip", "0"]


def test_demo_runs_from_another_folder(installed, tmp_path):
    config = tmp_path / "demo.yaml"
    config.write_text("scenario: train\nlevel: low\nseed: 0\nduration: 10.0\n")
    result = _run(installed, "-m", "hwround", "demo", "--config", str(config), "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "demo_train_low.png").is_file()
    assert "video of one episode (train_da3c_scratch.zip," in result.stdout  # the agent, not a fallback
