"""Mutation score per module from a finished ``mutmut run``, less the mutants argued equivalent.

    mutmut run                      # in the repository root (config: pyproject.toml [tool.mutmut])
    python tools/mutation_score.py  # same folder: table per module, survivors not explained

Equivalent mutants are listed in ``docs/mutation-equivalents.md``, one per line as
``- `MUTANT_NAME`: reason``. A listed mutant that mutmut now kills is reported too (the list
is tied to the code it was written for: mutmut numbers the mutants of a function in order).
Exit status 1 when a survivor is neither killed nor listed, so the command can gate a change.
"""

from __future__ import annotations

import argparse
import collections
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path.cwd()  # the repository root, where `mutmut run` was run
EQUIVALENTS = ROOT / "docs" / "mutation-equivalents.md"
# a mutant that crashes the interpreter (segfault) is one the suite noticed
KILLED = {"killed", "timeout", "caught by type check", "segfault"}


def module_of(mutant: str) -> str:
    """``armftc.plants.mujoco.xǁMujocoPlantǁ_integrate__mutmut_7`` -> ``armftc.plants.mujoco``."""
    head = re.split(r"\.x[_ǁ]", mutant, maxsplit=1)[0]
    return head


def read_results() -> dict[str, str]:
    try:
        out = subprocess.run(["mutmut", "results", "--all", "true"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout
    except FileNotFoundError:
        print("mutmut is not installed: pip install mutmut, then `mutmut run` in the "
              "repository root", file=sys.stderr)
        raise SystemExit(2) from None
    except subprocess.CalledProcessError as exc:
        detail = (exc.stderr or "").strip().splitlines()
        print("`mutmut results` failed" + (f": {detail[-1]}" if detail else ""),
              file=sys.stderr)
        raise SystemExit(2) from None
    results = {}
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep:
            results[name] = status
    return results


def read_equivalents(path: Path = EQUIVALENTS) -> dict[str, str]:
    if not path.exists():
        return {}
    pattern = re.compile(r"^- `([^`]+)`:\s*(.+)$")
    return {m.group(1): m.group(2) for m in map(pattern.match, path.read_text().splitlines()) if m}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    parser.add_argument("--limit", type=int, default=200, help="list at most this many")
    args = parser.parse_args(argv)
    results = read_results()
    if not results:
        print("no mutmut results: run `mutmut run` first", file=sys.stderr)
        return 2
    equivalent = read_equivalents()
    per_module: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    unexplained, stale = [], []
    for name, status in sorted(results.items()):
        c = per_module[module_of(name)]
        c["total"] += 1
        if status in KILLED:
            c["killed"] += 1
            if name in equivalent:
                stale.append(name)
        elif name in equivalent:
            c["equivalent"] += 1
        else:
            c[status] += 1
            unexplained.append((name, status))

    rows = []
    total = collections.Counter()
    for module, c in sorted(per_module.items()):
        total.update(c)
        rows.append((module, c))
    rows.append(("all", total))
    sep = " | " if args.markdown else "  "
    head = ["module", "mutants", "killed", "equivalent", "survived", "no tests", "other",
            "score", "score w/o equivalent"]
    lines = [sep.join(head)]
    if args.markdown:
        lines = ["| " + lines[0] + " |", "|" + "---|" * len(head)]
    for module, c in rows:
        live = c["total"] - c["equivalent"]
        cells = [module, str(c["total"]), str(c["killed"]), str(c["equivalent"]),
                 str(c["survived"]), str(c["no tests"]),
                 str(c["total"] - c["killed"] - c["equivalent"] - c["survived"] - c["no tests"]),
                 f"{100 * c['killed'] / c['total']:.1f} %",
                 f"{100 * c['killed'] / live:.1f} %" if live else "-"]
        line = sep.join(cells)
        lines.append("| " + line + " |" if args.markdown else line)
    print("\n".join(lines))
    if stale:
        print(f"\n{len(stale)} listed as equivalent but now killed (remove them from "
              f"{EQUIVALENTS.relative_to(ROOT)}):")
        print("\n".join(f"  {n}" for n in stale))
    if unexplained:
        print(f"\n{len(unexplained)} not killed and not listed as equivalent "
              f"(`mutmut show NAME` shows the diff):")
        print("\n".join(f"  {n}: {s}" for n, s in unexplained[:args.limit]))
        if len(unexplained) > args.limit:
            print(f"  ... and {len(unexplained) - args.limit} more (--limit)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
