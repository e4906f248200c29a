"""The paper's experiments and the project's studies, apart from the library: one package per study, each with
its scripts, its training configs (``configs/``), its generated report (``README.md``) and the command that
remakes it."""

from pathlib import Path

#: The project's root: the studies' commands name paths relative to it (they run from there).
ROOT = Path(__file__).resolve().parents[1]


def study_config(study: str, name: str) -> str:
    """The training config ``name`` of ``study``: its own ``studies/<study>/configs/<name>.yaml`` (as a path
    relative to the project's root, the way its commands name it), else ``name`` as given (a config the library
    ships, or a path)."""
    own = Path("studies") / study / "configs" / f"{name}.yaml"
    return own.as_posix() if (ROOT / own).is_file() else name
