"""Shared command-line plumbing of the scenarios: argument types that reject bad input with a
one-line message, and ``run_main`` that turns library ValueErrors into exit status 2."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Callable

__all__ = ["positive_float", "nonnegative_float", "positive_int", "nonnegative_int", "run_main",
           "prog_name", "command_name", "first_paragraph", "one_line", "UsageError"]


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


def first_paragraph(doc: str | None) -> str:
    """A module docstring's first paragraph as one sentence for ``--help`` (whole: a
    description cut at the first line break ends mid-sentence)."""
    para = (doc or "").strip().split("\n\n")[0]
    return " ".join(para.split())


def prog_name(default: str = "armftc") -> str:
    """The name the program was started by (``helix.py``, ``armftc-helix``), for messages."""
    return sys.argv[0].rsplit("/", 1)[-1] if sys.argv and sys.argv[0] else default


def command_name(default: str = "armftc") -> str:
    """How to run this program again, as the user can type it: ``python scenarios/helix.py``
    for a script, ``armftc-helix`` for an installed command (for printed hints)."""
    argv0 = sys.argv[0] if sys.argv and sys.argv[0] else ""
    if argv0.endswith(".py"):
        return f"python {argv0}"
    name = argv0.rsplit("/", 1)[-1]
    return name if name.startswith("armftc") else default


def run_main(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Call ``main(argv)``; a ValueError (bad input) becomes ``prog: error: ...`` and exit 2."""
    prog = prog_name()
    try:
        return main(argv)
    except ValueError as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:   # a write that failed while running (a full disk): no traceback
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return 1


def one_line(exc: BaseException) -> str:
    """An exception's message on one line: a multi-line reason (MuJoCo's XML errors put the
    cause on the second line) is joined, not cut."""
    text = str(exc) if str(exc) else type(exc).__name__
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        text = f"{exc.filename}: {exc.strerror}"
    return " ".join(part.strip() for part in text.splitlines() if part.strip())
