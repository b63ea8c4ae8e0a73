"""Where the MJCF models live: the package's own ``armftc.models`` (the repository's
``models/`` folder, shipped inside the wheel), found through :mod:`importlib.resources`,
never through the working directory."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["MODELS_DIR", "model_path"]

MODELS_DIR = Path(str(resources.files("armftc.models")))


def model_path(name: str | Path) -> Path:
    """Absolute path of a model.

    A bare file name (``"auv.xml"``, no folder part) names one of the package's models, even
    when a file of that name sits in the working directory; anything else (``"./auv.xml"``,
    ``"my/hull.xml"``, an absolute path) is a path on disk.

    Raises ValueError naming the path when the file does not exist.
    """
    p = Path(name)
    if not p.is_absolute() and p.parent == Path(".") and not str(name).startswith("."):
        p = MODELS_DIR / p
    if not p.is_file():
        raise ValueError(f"model file not found: {p} (expected an MJCF file; the package's "
                         f"models are in {MODELS_DIR})")
    return p.resolve()
