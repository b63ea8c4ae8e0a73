"""Where the MJCF models live: ``models/`` beside the package, found from this file, never
from the working directory (an editable install or a source checkout)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["MODELS_DIR", "model_path"]

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


def model_path(name: str | Path) -> Path:
    """Absolute path of a model: a file name inside ``models/`` or any existing path.

    Raises ValueError naming the path when the file does not exist.
    """
    p = Path(name)
    if not p.is_absolute() and not p.exists():
        p = MODELS_DIR / p
    if not p.is_file():
        raise ValueError(f"model file not found: {p} (expected an MJCF file; the package's "
                         f"models are in {MODELS_DIR})")
    return p.resolve()
