"""Where a shipped model is found: one function, from a checkout and from an installed wheel alike.

A model is named by a path (``models/train_da3c_scratch.zip``, as the docs and reports spell it) or by a shipped
model's name (``passives_learned``). A file at the path, as given, wins; otherwise a bare name or a path in
``models/`` is looked up by its file name (a path into any other folder is that folder's file or nothing), in
order, in the folders of :func:`model_dirs`: ``$HWROUND_MODELS``, the checkout's ``models/`` (when this package
lies in one) and the models the package itself carries (``hwround/models/``: those its defaults name, so that
they work from a wheel; the learned passives' shared policy). Nothing is downloaded.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The models the package carries (package data): those its defaults name.
PACKAGE_MODELS = Path(__file__).resolve().parents[1] / "models"
#: A folder of further models, looked up first (e.g. a copy of the repository's ``models/`` beside a wheel).
MODELS_VARIABLE = "HWROUND_MODELS"


#: The environment variable that lets model files run code when loaded: ``1`` (what ``--trust-model`` sets, so
#: that the evaluation workers a command starts inherit it).
TRUST_VARIABLE = "HWROUND_TRUST_MODELS"


def trusted_models() -> bool:
    """Whether model files may run code when loaded (``$HWROUND_TRUST_MODELS`` is ``1``). By default they may not:
    a file's pickled attributes are read by a restricted unpickler (:mod:`sb3_dA3C.common.model_file`)."""
    return os.environ.get(TRUST_VARIABLE, "") == "1"


def checkout_models() -> Path | None:
    """The repository's ``models/`` when this package is the checkout's own (an editable install or a source
    tree: the folder above the package holds ``pyproject.toml`` and ``models/``); None from a wheel."""
    root = PACKAGE_MODELS.parents[1]
    models = root / "models"
    return models if (root / "pyproject.toml").is_file() and models.is_dir() else None


def model_dirs() -> list[Path]:
    """The folders a model's file name is looked up in, first first."""
    dirs = [Path(os.environ[MODELS_VARIABLE])] if os.environ.get(MODELS_VARIABLE) else []
    checkout = checkout_models()
    return dirs + ([checkout] if checkout is not None else []) + [PACKAGE_MODELS]


def shipped_names() -> list[str]:
    """The names of the models :func:`model_dirs` hold (file names without ``.zip``)."""
    return sorted({p.stem for d in model_dirs() if d.is_dir() for p in d.glob("*.zip")})


def find_model(path: str | Path) -> Path | None:
    """The file a model path or name stands for (see the module's docstring); None when there is none."""
    given = Path(path)
    if given.is_file():
        return given
    if given.is_absolute() or given.parent not in (Path("."), Path("models")):
        return None  # a path into another folder means that folder: a typo there is not a shipped model
    name = given.name if given.suffix == ".zip" else f"{given.name}.zip"
    return next((d / name for d in model_dirs() if (d / name).is_file()), None)


def resolve_model(path: str | Path) -> Path:
    """The file a model path or name stands for.

    :raises FileNotFoundError: none, naming where it was looked for and the shipped models.
    """
    found = find_model(path)
    if found is None:
        where = ", ".join(str(d) for d in model_dirs())
        raise FileNotFoundError(
            f"no model {str(path)!r}: not a file, nor a model in {where}; shipped: {', '.join(shipped_names())}"
        )
    return found
