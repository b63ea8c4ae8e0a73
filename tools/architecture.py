"""The package's plan, measured: lines per subpackage, the import graph (arrows, circles,
imports that run upward through the floors), functions over the length limit and public
functions with more than 12 parameters.

    python tools/architecture.py            # the figures
    python tools/architecture.py --check    # exit 1 where a limit is broken

Every ``import`` and ``from ... import`` of an armftc module counts as an arrow, at module
level or inside a function (a lazy import is still a dependency). A module's floor is the
first entry of ``FLOORS`` whose prefix names it; an arrow runs upward when it goes to a
higher floor. Circles are the strongly connected components of the module graph with more
than one module. The kernels (``armftc.engine``) are exempt from the function-length limit:
a compiled loop is one function by necessity. Every parameter counts towards the parameter
limit, keyword-only ones too (self and cls do not); the report also gives how many of them
are positional.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "armftc"

#: floors from the bottom up: (name, module prefixes; "armftc" names the package's
#: ``__init__`` alone, whose public names are what users and the programs import).
FLOORS = (
    ("engine", ("armftc.engine",)),
    ("base", ("armftc.errors", "armftc.outputs", "armftc._version")),
    ("model", ("armftc.model",)),
    ("vehicles", ("armftc.vehicles", "armftc.models")),
    ("plants", ("armftc.plants",)),
    ("controllers", ("armftc.controllers",)),
    ("sim", ("armftc.sim",)),
    ("viz", ("armftc.viz",)),
    ("campaign", ("armftc.campaign",)),
    ("tune", ("armftc.tune",)),
    ("api", ("armftc",)),                # the package's own namespace: what users import
    ("apps", ("armftc.apps",)),
)
MAX_FUNCTION_LINES = 120
MAX_PUBLIC_PARAMETERS = 12


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def floor_of(module: str) -> int:
    for i, (_, prefixes) in enumerate(FLOORS):
        if any(module == p or (p != "armftc" and module.startswith(p + "."))
               for p in prefixes):
            return i
    return len(FLOORS) - 1


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(path: Path, modules: set[str]) -> set[str]:
    """The armftc modules ``path`` imports (``from pkg import mod`` counts as ``pkg.mod``
    where that is a module)."""
    me = module_name(path)
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            src = _resolve(me, path.name == "__init__.py", node)
            names = [f"{src}.{a.name}" if f"{src}.{a.name}" in modules else src
                     for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name != me and name.startswith("armftc"):
                out.add(name)
    return out


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def long_functions(path: Path, exempt: bool) -> list[tuple[str, int]]:
    if exempt:
        return []
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > MAX_FUNCTION_LINES:
                out.append((f"{module_name(path)}.{node.name}", n))
    return out


def wide_public_functions(path: Path) -> list[tuple[str, int]]:
    """(name, parameters, positional ones) of the public functions and methods (no leading
    underscore in the module path or the name) with more than MAX_PUBLIC_PARAMETERS
    parameters (self and cls not counted)."""
    mod = module_name(path)
    if any(part.startswith("_") for part in mod.split(".")):
        return []
    out = []

    def visit(node, prefix, public):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}.{child.name}", public and not child.name.startswith("_"))
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = child.name
                if public and (not name.startswith("_") or name == "__init__"):
                    a = child.args
                    positional = [p.arg for p in a.posonlyargs + a.args
                                  if p.arg not in ("self", "cls")]
                    n = len(positional) + len(a.kwonlyargs)
                    if n > MAX_PUBLIC_PARAMETERS:
                        out.append((f"{prefix}.{name}", n, len(positional)))

    visit(ast.parse(path.read_text()), mod, True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--check", action="store_true", help="exit 1 where a limit is broken")
    ap.add_argument("--max-upward", type=int, default=1)
    args = ap.parse_args(argv)
    files = sorted(PACKAGE.rglob("*.py"))
    modules = {module_name(f) for f in files}
    graph = {module_name(f): imports_of(f, modules) for f in files}

    lines = defaultdict(lambda: [0, 0])
    for f in files:
        parts = module_name(f).split(".")
        key = ".".join(parts[:2]) if (PACKAGE / parts[1] if len(parts) > 1 else PACKAGE).is_dir() \
            and len(parts) > 1 else "armftc (top level)"
        lines[key][0] += 1
        lines[key][1] += len(f.read_text().splitlines())
    print(f"{'subpackage':<28} {'files':>5} {'lines':>6}")
    for key in sorted(lines):
        print(f"{key:<28} {lines[key][0]:>5} {lines[key][1]:>6}")
    print(f"{'total':<28} {len(files):>5} {sum(v[1] for v in lines.values()):>6}\n")

    arrows = [(a, b) for a in sorted(graph) for b in sorted(graph[a])]
    upward = [(a, b) for a, b in arrows if floor_of(b) > floor_of(a)]
    loops = circles(graph)
    print(f"{len(arrows)} import arrows, {len(loops)} circles, {len(upward)} upward")
    for comp in loops:
        print(f"  circle: {' <-> '.join(comp)}")
    for a, b in upward:
        print(f"  upward: {a} ({FLOORS[floor_of(a)][0]}) -> {b} ({FLOORS[floor_of(b)][0]})")
    engine_out = sorted({b for a, b in arrows if a.startswith("armftc.engine")
                         and not b.startswith("armftc.engine")})
    print(f"engine imports outside armftc.engine: {', '.join(engine_out) or 'none'}")

    longs = [x for f in files for x in long_functions(f, module_name(f).startswith(
        "armftc.engine"))]
    wides = [x for f in files for x in wide_public_functions(f)]
    print(f"\nfunctions over {MAX_FUNCTION_LINES} lines (outside the engine): {len(longs)}")
    for name, n in longs:
        print(f"  {name}: {n} lines")
    print(f"public functions with more than {MAX_PUBLIC_PARAMETERS} parameters: {len(wides)}")
    for name, n, positional in wides:
        print(f"  {name}: {n} parameters ({positional} positional)")
    bad = loops or len(upward) > args.max_upward or engine_out or longs or wides
    return 1 if (args.check and bad) else 0


if __name__ == "__main__":
    sys.exit(main())
