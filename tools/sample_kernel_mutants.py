"""A sampled mutation test of the compiled kernels, which mutmut cannot mutate (it skips
decorated functions, and its trampolines could not run inside numba code).

    python tools/sample_kernel_mutants.py [--n 60] [--seed 0] [--workers 2]
                                          [--file armftc/engine/kernels.py]

Lists the mutation sites of the file's functions (an arithmetic operator swapped, a
comparison turned round, a number changed, a negation dropped), draws ``--n`` of them with
``--seed``, and for each one writes the mutated file into a copy of the repository, lets
numba compile it afresh with bounds checking and runs the fast test selection
(``-m "not slow" -x``) there. A mutant is killed when a test fails (or the run times out). Prints each survivor's line
and exits 1 if any survived. It takes about a minute per mutant and worker.
"""

from __future__ import annotations

import argparse
import ast
import copy
import os
import random
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
         ast.Pow: ast.Mult, ast.Mod: ast.Mult}
_CMP = {ast.Lt: ast.GtE, ast.LtE: ast.Gt, ast.Gt: ast.LtE, ast.GtE: ast.Lt, ast.Eq: ast.NotEq,
        ast.NotEq: ast.Eq}


def _sites(tree: ast.Module) -> list[tuple[int, str]]:
    """(index, description) of every mutation site inside a function body."""
    out = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef):
            continue
        for node in ast.walk(fn):
            if getattr(node, "lineno", None) is None or node is fn:
                continue
            if isinstance(node, ast.BinOp) and type(node.op) in _SWAP:
                out.append((node, "binop"))
            elif isinstance(node, ast.AugAssign) and type(node.op) in _SWAP:
                out.append((node, "augassign"))
            elif isinstance(node, ast.Compare) and type(node.ops[0]) in _CMP:
                out.append((node, "compare"))
            elif isinstance(node, ast.Constant) and type(node.value) in (int, float) \
                    and not isinstance(node.value, bool):
                out.append((node, "constant"))
            elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
                out.append((node, "negation"))
    return out


def _mutate(tree: ast.Module, k: int) -> tuple[str, str]:
    """The source with site k mutated, and a one-line description."""
    tree = copy.deepcopy(tree)
    node, kind = _sites(tree)[k]
    line = node.lineno
    if kind in ("binop", "augassign"):
        old = type(node.op)
        node.op = _SWAP[old]()
        what = f"{old.__name__} -> {type(node.op).__name__}"
    elif kind == "compare":
        old = type(node.ops[0])
        node.ops[0] = _CMP[old]()
        what = f"{old.__name__} -> {type(node.ops[0]).__name__}"
    elif kind == "constant":
        old = node.value
        node.value = type(old)(old + 1) if old == 0 else type(old)(old * 2)
        what = f"{old!r} -> {node.value!r}"
    else:
        what = "drop unary minus"
        node.op = ast.UAdd()
    return ast.unparse(tree), f"line {line}: {kind} {what}"


def _copy_repo(dest: Path) -> None:
    for name in ("armftc", "models", "tests", "examples", "pyproject.toml"):
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns(
                "__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(src, dest / name)


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--file", default="armftc/engine/kernels.py")
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--sites", default=None,
                    help="comma-separated site numbers to test instead of a sample")
    args = ap.parse_args()
    rel = Path(args.file)
    tree = ast.parse((ROOT / rel).read_text())
    sites = _sites(tree)
    if args.sites:
        picks = sorted(int(v) for v in args.sites.split(","))
    else:
        picks = sorted(random.Random(args.seed).sample(range(len(sites)),
                                                       min(args.n, len(sites))))
    print(f"{rel}: {len(sites)} mutation sites, testing {len(picks)} (seed {args.seed})",
          flush=True)
    base = Path(tempfile.mkdtemp(prefix="kernel-mutants-"))
    slots = []
    for w in range(args.workers):
        d = base / f"w{w}"
        d.mkdir()
        _copy_repo(d)
        slots.append(d)
    free = list(slots)
    import threading
    lock = threading.Lock()

    def run(k: int):
        with lock:
            d = free.pop()
        try:
            src, what = _mutate(tree, k)
            (d / rel).write_text(src)
            # bounds checking on: an index mutated past an array's end must not pass by
            # reading or writing the neighbouring buffer
            env = dict(os.environ, PYTHONPATH=str(d), NUMBA_CACHE_DIR=str(d / ".numba"),
                       NUMBA_BOUNDSCHECK="1")
            shutil.rmtree(d / ".numba", ignore_errors=True)
            try:
                r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow",
                                    "-p", "no:cacheprovider"], cwd=d, env=env,
                                   capture_output=True, text=True, timeout=args.timeout)
                killed = r.returncode != 0
                how = "tests failed" if killed else "survived"
            except subprocess.TimeoutExpired:
                killed, how = True, "timed out"
            (d / rel).write_text((ROOT / rel).read_text())
            return k, what, killed, how
        finally:
            with lock:
                free.append(d)

    survivors, killed_n = [], 0
    with ThreadPoolExecutor(args.workers) as pool:
        for k, what, killed, how in pool.map(run, picks):
            killed_n += killed
            print(f"  mutant {k:4d} {what:<40} {how}", flush=True)
            if not killed:
                survivors.append(what)
    shutil.rmtree(base, ignore_errors=True)
    print(f"\n{killed_n} of {len(picks)} killed ({100 * killed_n / len(picks):.1f} %)")
    for s in survivors:
        print(f"  survived: {s}")
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
