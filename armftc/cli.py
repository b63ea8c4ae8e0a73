"""Shared command-line plumbing of the scenarios: argument types that reject bad input with a
one-line message, and ``run_main`` that turns library ValueErrors into exit status 2."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Callable

__all__ = ["positive_float", "nonnegative_float", "positive_int", "nonnegative_int", "run_main",
           "prog_name", "UsageError"]


class UsageError(ValueError):
    """Bad command-line input discovered after parsing (exit status 2)."""


def _number(text: str, *, strict: bool) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0 or (strict and v == 0):
        raise argparse.ArgumentTypeError(
            f"expected a finite number {'>' if strict else '>='} 0, got {text!r}")
    return v


def positive_float(text: str) -> float:
    return _number(text, strict=True)


def nonnegative_float(text: str) -> float:
    return _number(text, strict=False)


def _integer(text: str, *, strict: bool) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0 or (strict and v == 0):
        raise argparse.ArgumentTypeError(
            f"expected an integer {'>' if strict else '>='} 0, got {text!r}")
    return v


def positive_int(text: str) -> int:
    return _integer(text, strict=True)


def nonnegative_int(text: str) -> int:
    return _integer(text, strict=False)


def prog_name(default: str = "armftc") -> str:
    """The name the program was started by (``helix.py``, ``armftc-helix``), for messages."""
    return sys.argv[0].rsplit("/", 1)[-1] if sys.argv and sys.argv[0] else default


def run_main(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Call ``main(argv)``; a ValueError (bad input) becomes ``prog: error: ...`` and exit 2."""
    prog = prog_name()
    try:
        return main(argv)
    except ValueError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"{prog}: error: {msg}", file=sys.stderr)
        return 2
