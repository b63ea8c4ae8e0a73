"""Mutation testing of the compiled kernels, per function: mutmut cannot mutate them (it skips
decorated functions, and its trampolines could not run inside numba code).

    python tools/sample_kernel_mutants.py                     # 10 sites per function, all 4 files
    python tools/sample_kernel_mutants.py --all               # every site
    python tools/sample_kernel_mutants.py --part 1/4          # a quarter of the list (resumable)
    python tools/sample_kernel_mutants.py --report            # scores per function, from the journal
    python tools/sample_kernel_mutants.py --list              # the sites, nothing run
    python tools/sample_kernel_mutants.py --files armftc/engine/effects.py --sites 12,40
    python tools/sample_kernel_mutants.py --skip-functions closed_loop,regressor   # or --functions

Lists the mutation sites of every function in the kernel files (an arithmetic operator
swapped, a comparison turned round, a number changed, a negation dropped), each one named by
its file, its function and the expression it changes. By default it takes ``--per-function``
of them from each function (all of a function that has fewer), drawn with ``--seed``: a
sample stratified by function, so that every kernel gets a score. For each mutant it writes
the mutated file into a copy of the repository, lets numba compile it afresh with bounds
checking and runs the fast test selection (``-m "not slow" -x``) there; a mutant is killed
when a test fails or the run times out.

The tests run in an order that finds a kill early, and that still says which tests killed a
mutant before this issue's tests existed: first the older test files, then ``NEW_TESTS``; in
each group first the files and tests whose failures killed mutants of the same function (then
of the same file) in the journal, then the rest, quickest first (the unmutated copy's run
measures each test). So a mutant is killed *by the older suite* exactly when its first failure
is not in ``NEW_TESTS``, and ``--report`` gives both scores.

Every result is appended to a journal (``--journal``, one JSON line per mutant, keyed by the
function's name and source hash and the site's place in it, so that editing one function
leaves the results of the others valid), and a site already in the journal for the same
function source is not run again: an interrupted or partial run (``--part I/N``) is resumed by the
same command, and parts run on different days add up. ``--report`` prints the score of each
function and every survivor, and exits 1 if a survivor is not explained in
docs/mutation-equivalents.md (a line that starts with ``- `` and the survivor's name in
backquotes).

numba's on-disk cache cannot tell that a cached caller in another module compiled in the
mutated function, so each worker compiles the engine once (``armftc-warmup``, into a snapshot)
and each mutant starts from that snapshot less the cache files of the mutated module and of
every engine module that imports it, directly or through ``kernels`` (``stale_modules``):
those recompile with the mutant, the others load as they were compiled from the unmutated
source (``--cold`` recompiles everything, the older way). A mutant of ``loop.py`` so
recompiles about two thirds of the engine, one of ``lockstep.py`` a small part. A mutant the
tests kill costs 1 to 1.5 minutes of a core cold, a survivor 2.5 (the whole fast selection).
"""

from __future__ import annotations

import argparse
import ast
import copy
import functools
import hashlib
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILES = ("armftc/engine/signals.py", "armftc/engine/model4.py",
         "armftc/engine/mujoco_step.py", "armftc/engine/laws.py", "armftc/engine/loop.py",
         "armftc/engine/effects.py", "armftc/engine/allocation.py",
         "armftc/engine/lockstep.py", "armftc/engine/packed.py")
EQUIVALENTS = ROOT / "docs" / "mutation-equivalents.md"
_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
         ast.Pow: ast.Mult, ast.Mod: ast.Mult}
_CMP = {ast.Lt: ast.GtE, ast.LtE: ast.Gt, ast.Gt: ast.LtE, ast.GtE: ast.Lt, ast.Eq: ast.NotEq,
        ast.NotEq: ast.Eq}


def _kind(node) -> str | None:
    if isinstance(node, ast.BinOp) and type(node.op) in _SWAP:
        return "binop"
    if isinstance(node, ast.AugAssign) and type(node.op) in _SWAP:
        return "augassign"
    if isinstance(node, ast.Compare) and type(node.ops[0]) in _CMP:
        return "compare"
    if isinstance(node, ast.Constant) and type(node.value) in (int, float) \
            and not isinstance(node.value, bool):
        return "constant"
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return "negation"
    return None


def _sites(tree: ast.Module) -> list[tuple[ast.AST, str, str]]:
    """(node, kind, function) of every mutation site inside a function body, in source
    order; a site belongs to its innermost function. The numbering is the same for the same
    source, so a site is named by its index."""
    out = []

    def visit(node, fn):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, child.name if fn is None else f"{fn}.{child.name}")
                continue
            if fn is not None and getattr(child, "lineno", None) is not None:
                kind = _kind(child)
                if kind is not None:
                    out.append((child, kind, fn))
            visit(child, fn)

    visit(tree, None)
    return out


def _mutate(tree: ast.Module, k: int) -> tuple[str, str]:
    """The source with site k mutated, and what changed (``a + b`` binop Add -> Sub)."""
    tree = copy.deepcopy(tree)
    node, kind, _ = _sites(tree)[k]
    before = ast.unparse(node)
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
    if len(before) > 60:
        before = before[:57] + "..."
    return ast.unparse(tree), f"`{before}` {kind} {what}"


def site_name(rel: str, fn: str, what: str) -> str:
    """The name of a mutant in reports and in docs/mutation-equivalents.md."""
    return f"{Path(rel).name}:{fn}: {what}"


def _first_failure(out: str) -> str:
    """The first test that failed, from pytest's short summary (or its last line)."""
    for line in out.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line.split(" - ")[0].split(" ", 1)[1]
    lines = out.strip().splitlines()
    return lines[-1] if lines else "?"


#: the test files this issue added: a mutant only they kill was missed by the older suite
NEW_TESTS = ("tests/test_invariants.py", "tests/test_mutant_holes.py")
_PLUGIN = "_kernel_mutant_order"
_PLUGIN_SRC = '''"""Orders the tests (MUTANT_ORDER: JSON {"new": [test files], "rank": {nodeid: rank}}:
the files in "new" last, in each group by rank, unranked ones after, in file order; with
"new_first", the files in "new" first and the unranked ones before the ranked) and
records each test's duration (MUTANT_DURATIONS: where to write {nodeid: seconds}); with
MUTANT_TEST_TIMEOUT (seconds), a test that runs longer ends the session at once with exit
status 124, its node id written to the file MUTANT_TIMED_OUT (a watchdog thread: the
kernels release the GIL, so it runs while a mutated loop spins)."""
import json
import os
import threading

import pytest

_durations = {}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    limit = float(os.environ.get("MUTANT_TEST_TIMEOUT", "0") or 0)
    timer = None
    if limit > 0:
        def expire():
            with open(os.environ["MUTANT_TIMED_OUT"], "w") as f:
                f.write(item.nodeid)
            os._exit(124)
        timer = threading.Timer(limit, expire)
        timer.daemon = True
        timer.start()
    try:
        yield
    finally:
        if timer is not None:
            timer.cancel()


def pytest_collection_modifyitems(session, config, items):
    path = os.environ.get("MUTANT_ORDER")
    if path:
        with open(path) as f:
            order = json.load(f)
        rank, new = order["rank"], tuple(order["new"])
        first = bool(order.get("new_first", False))
        big = float(len(rank) + 1)
        index = {id(it): i for i, it in enumerate(items)}
        # unranked: tests the durations do not know, written since they were measured; a
        # survivor run again has met only the measured ones, so its unknown ones go first
        unknown = -1.0 if first else big
        items[:] = sorted(items, key=lambda it: ((it.nodeid.split("::", 1)[0] in new) != first,
                                                 rank.get(it.nodeid, unknown), index[id(it)]))


def pytest_runtest_logreport(report):
    _durations[report.nodeid] = _durations.get(report.nodeid, 0.0) + report.duration


def pytest_sessionfinish(session, exitstatus):
    path = os.environ.get("MUTANT_DURATIONS")
    if path:
        with open(path, "w") as f:
            json.dump(_durations, f)
'''


def _timed_out_test(d: Path) -> str | None:
    """The test the plugin's watchdog stopped in the last run in the copy ``d``, or None."""
    f = d / ".timed_out"
    return (f.read_text().strip() or None) if f.is_file() else None


def _is_new(nodeid: str) -> bool:
    return nodeid.split("::", 1)[0] in NEW_TESTS


def _order(durations: dict[str, float], kills: list[dict], rel: str, fn: str,
           new_first: bool = False) -> dict:
    """The plugin's order for a mutant of ``fn`` in ``rel``: older tests before NEW_TESTS
    (with ``new_first``, NEW_TESTS before the older ones: for a survivor run again, which
    the older tests have already let pass); in each, the files whose tests killed mutants of this function (then of
    this file) first, and in each file its killers first, then the quickest first
    (``durations``: the unmutated run's seconds of each test; empty: file order). A killer
    the durations do not know (a test added after they were measured) is ranked by its
    kills all the same, as taking no time: left unranked it would run after every ranked
    test, the whole fast selection before the one test known to kill."""
    weight = defaultdict(float)            # test -> how much its past kills say
    for e in kills:
        test = _killer(e)
        weight[test] += 100.0 if (e["file"], e["function"]) == (rel, fn) else \
            10.0 if e["file"] == rel else 1.0
    tests = set(durations) | set(weight)
    files = defaultdict(lambda: [0.0, 0.0])  # file -> [kill weight, seconds]
    for test in tests:
        f = files[test.split("::", 1)[0]]
        f[0] += weight.get(test, 0.0)
        f[1] += durations.get(test, 0.0)

    def key(test):
        name = test.split("::", 1)[0]
        w, sec = files[name]
        return (_is_new(test), -w, sec, name, -weight.get(test, 0.0), durations.get(test, 0.0))

    return {"new": list(NEW_TESTS), "new_first": bool(new_first),
            "rank": {t: i for i, t in enumerate(sorted(tests, key=key))}}


@functools.lru_cache(maxsize=None)
def stale_modules(rel: str) -> frozenset[str]:
    """The engine modules (by stem) whose cached machine code a mutant of ``rel`` makes
    stale: the mutated module and every engine module that imports it, directly or through
    another (``kernels`` re-exports four of them), by the import graph that
    ``tools/architecture.py`` checks. A module that imports none of these cannot call the
    mutated code, so its cached code is the unmutated source's."""
    import architecture          # tools/, beside this file
    files = sorted((ROOT / "armftc").rglob("*.py"))
    modules = {architecture.module_name(f) for f in files}
    engine = [f for f in files if f.parent == ROOT / "armftc" / "engine"]
    graph = {f.stem: {m.rsplit(".", 1)[1] for m in architecture.imports_of(f, modules)
                      if m.startswith("armftc.engine.")} for f in engine}
    stale = {Path(rel).stem}
    grown = True
    while grown:
        grown = False
        for mod, deps in graph.items():
            if mod not in stale and deps & stale:
                stale.add(mod)
                grown = True
    return frozenset(stale)


def _warm_cache(d: Path) -> None:
    """Compile the unmutated engine of the copy ``d`` into ``d/.numba-warm`` (the cache's
    paths name the copy's directory, so each worker has its own)."""
    env = dict(_env(d), NUMBA_CACHE_DIR=str(d / ".numba-warm"))
    r = subprocess.run([sys.executable, "-c", "from armftc.apps.warmup import cli; cli()"],
                       cwd=d, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"armftc-warmup failed in {d}: {r.stderr.strip()[-300:]}")


def _seed_cache(d: Path, stale: frozenset[str]) -> None:
    """``d/.numba`` = the warm snapshot without the cache files of the ``stale`` modules."""
    shutil.rmtree(d / ".numba", ignore_errors=True)
    warm = d / ".numba-warm"
    if not warm.is_dir():
        return
    shutil.copytree(warm, d / ".numba")
    for f in (d / ".numba").rglob("*"):
        if f.is_file() and f.name.split(".", 1)[0] in stale:
            f.unlink()


def _env(d: Path) -> dict:
    # bounds checking on: an index mutated past an array's end must not pass by reading or
    # writing the neighbouring buffer
    return dict(os.environ, PYTHONPATH=str(d), NUMBA_CACHE_DIR=str(d / ".numba"),
                NUMBA_BOUNDSCHECK="1")


def _pytest(d: Path, timeout: float, order: dict | None = None, durations_out: Path | None = None,
            stale: frozenset[str] | None = None, test_timeout: float = 0.0):
    """The fast selection in the copy ``d``; numba's cache seeded from the warm snapshot less
    the ``stale`` modules (None: every kernel compiled afresh); ``test_timeout`` > 0: a
    single test running longer ends the run (exit status 124, the plugin names it)."""
    env = _env(d)
    env.pop("MUTANT_ORDER", None)
    env.pop("MUTANT_DURATIONS", None)
    env.pop("MUTANT_TEST_TIMEOUT", None)
    (d / ".timed_out").unlink(missing_ok=True)
    if test_timeout > 0:
        env["MUTANT_TEST_TIMEOUT"] = repr(float(test_timeout))
        env["MUTANT_TIMED_OUT"] = str(d / ".timed_out")
    if order is not None:
        (d / ".order.json").write_text(json.dumps(order))
        env["MUTANT_ORDER"] = str(d / ".order.json")
    if durations_out is not None:
        env["MUTANT_DURATIONS"] = str(durations_out)
    (d / f"{_PLUGIN}.py").write_text(_PLUGIN_SRC)
    if stale is None:
        shutil.rmtree(d / ".numba", ignore_errors=True)
    else:
        _seed_cache(d, stale)
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow",
                           "-p", "no:cacheprovider", "-p", _PLUGIN], cwd=d, env=env,
                          capture_output=True, text=True, timeout=timeout)


def _copy_repo(dest: Path) -> None:
    for name in ("armftc", "models", "tests", "examples", "scenarios", "tools", "docs",
                 "pyproject.toml"):        # docs: a test holds a table's header to them
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns(
                "__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(src, dest / name)


class Journal:
    """Results, one JSON object a line: file, function, fn_sha (of the function's source),
    local (the site's place among the function's), site (its number in the file then),
    what, killed, how, seconds."""

    def __init__(self, path: Path):
        self.path = path
        self.lock = threading.Lock()

    def read(self) -> list[dict]:
        if not self.path.is_file():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:     # a line cut by a kill: run that site again
                continue
        return out

    def append(self, entry: dict) -> None:
        with self.lock:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "a") as f:
                f.write(json.dumps(entry) + "\n")
                f.flush()
                os.fsync(f.fileno())


def _functions(text: str, tree: ast.Module) -> dict[str, tuple[str, list[int]]]:
    """function -> (hash of its source, its sites' numbers in the file, in order)."""
    nodes = {}

    def visit(node, fn):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = child.name if fn is None else f"{fn}.{child.name}"
                nodes[name] = child
                visit(child, name)
            else:
                visit(child, fn)

    visit(tree, None)
    by_fn = defaultdict(list)
    for k, (_, _, fn) in enumerate(_sites(tree)):
        by_fn[fn].append(k)
    return {fn: (hashlib.sha256(ast.get_source_segment(text, nodes[fn]).encode())
                 .hexdigest()[:16], ks) for fn, ks in by_fn.items()}


def _key(e: dict) -> tuple:
    """A result's identity: the function (by name and source) and the site's place in it,
    so that editing one function leaves the results of the others valid, and a function
    moved to another file unchanged keeps its results."""
    return e["function"], e.get("fn_sha"), e.get("local")


def _plan(files, per_function: int | None, seed: int, only: list[int] | None,
          journal: list[dict]):
    """[(rel, text, tree, site, function, fn_sha, local)] to test: every site (per_function
    None), or of each function at least ``per_function`` sites (all where it has fewer): the
    ones the journal holds for its present source, and more drawn with a generator seeded
    by the file and the function."""
    have = defaultdict(set)
    for e in journal:
        have[(e["function"], e.get("fn_sha"))].add(e.get("local"))
    plan = []
    for rel in files:
        text = (ROOT / rel).read_text()
        tree = ast.parse(text)
        for fn, (fn_sha, ks) in sorted(_functions(text, tree).items()):
            if only is not None:
                locals_ = [i for i, k in enumerate(ks) if k in only]
            elif per_function is None or len(ks) <= per_function:
                locals_ = list(range(len(ks)))
            else:
                done = {i for i in have[(fn, fn_sha)] if i is not None}
                extra = [i for i in random.Random(f"{seed}:{rel}:{fn}").sample(
                    range(len(ks)), len(ks)) if i not in done]
                locals_ = sorted(done | set(extra[:max(0, per_function - len(done))]))
            plan += [(rel, text, tree, ks[i], fn, fn_sha, i) for i in locals_]
    return plan


def migrate(journal: "Journal", files) -> int:
    """Give the results that predate per-function keys their function's source hash and
    place, where the file is still as they ran it; returns how many it updated."""
    entries, n = journal.read(), 0
    for rel in files:
        text = (ROOT / rel).read_text()
        sha = hashlib.sha256(text.encode()).hexdigest()[:16]
        table = _functions(text, ast.parse(text))
        for e in entries:
            if e["file"] == rel and "fn_sha" not in e and e.get("sha") == sha:
                fn_sha, ks = table[e["function"]]
                e["fn_sha"], e["local"] = fn_sha, ks.index(e["site"])
                n += 1
    if n:
        tmp = journal.path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(e) + "\n" for e in entries))
        os.replace(tmp, journal.path)
    return n


def _explained() -> set[str]:
    names = set()
    if EQUIVALENTS.is_file():
        for line in EQUIVALENTS.read_text().splitlines():
            if line.startswith("- `") and "`" in line[3:]:
                names.add(line[3:line.index("`", 3)].strip())
            if line.startswith("- ``") and "``" in line[4:]:
                names.add(line[4:line.index("``", 4)].strip())
    return names


def _killer(e: dict) -> str:
    """The test that killed the journal entry ``e`` (its "how" without the prefix)."""
    return e["how"].removeprefix("tests failed: ").removeprefix("test timed out: ")


def _killed_by_older(e: dict) -> bool:
    return e["killed"] and not _is_new(_killer(e))


def report(journal: Journal, files) -> int:
    """Per-function scores from the journal (latest content of each file only): ``score``
    with the whole fast selection, ``before`` with the older tests alone (NEW_TESTS left
    out); equivalent mutants count as killed in both."""
    tables = {}
    for rel in files:
        text = (ROOT / rel).read_text()
        tables[rel] = _functions(text, ast.parse(text))
    where = {(fn, t[0]): rel for rel, table in tables.items() for fn, t in table.items()}
    entries = {}
    for e in journal.read():
        rel = where.get((e["function"], e.get("fn_sha")))
        if rel is not None:                          # the latest result of a site counts
            entries[_key(e)] = dict(e, file=rel)
    explained = _explained()
    unexplained = []
    print(f"{'function':<44} {'sites':>5} {'run':>4} {'killed':>6} {'older':>5} {'equiv':>5} "
          f"{'alive':>5} {'score':>6} {'before':>6}")

    def pct(a, n):
        return f"{100 * a / n:5.1f}%" if n else "     -"

    for rel in files:
        sites = _sites(ast.parse((ROOT / rel).read_text()))
        n_by_fn = defaultdict(int)
        for _, _, fn in sites:
            n_by_fn[fn] += 1
        stats = defaultdict(lambda: [0, 0, 0, 0, 0])  # run, killed, by older, equiv, alive
        for e in entries.values():
            if e["file"] != rel:
                continue
            s = stats[e["function"]]
            s[0] += 1
            if e["killed"]:
                s[1] += 1
                s[2] += _killed_by_older(e)
            elif site_name(rel, e["function"], e["what"]) in explained:
                s[3] += 1
            else:
                s[4] += 1
                unexplained.append(site_name(rel, e["function"], e["what"]))
        tot = [0] * 5
        for fn in sorted(n_by_fn):
            s = stats.get(fn, [0] * 5)
            tot = [a + b for a, b in zip(tot, s)]
            print(f"{Path(rel).name + ':' + fn:<44} {n_by_fn[fn]:>5} {s[0]:>4} {s[1]:>6} "
                  f"{s[2]:>5} {s[3]:>5} {s[4]:>5} {pct(s[1] + s[3], s[0]):>6} "
                  f"{pct(s[2] + s[3], s[0]):>6}")
        print(f"{Path(rel).name + ' (all)':<44} {len(sites):>5} {tot[0]:>4} {tot[1]:>6} "
              f"{tot[2]:>5} {tot[3]:>5} {tot[4]:>5} {pct(tot[1] + tot[3], tot[0]):>6} "
              f"{pct(tot[2] + tot[3], tot[0]):>6}\n")
    for name in unexplained:
        print(f"  survived, not explained: {name}")
    return 1 if unexplained else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--files", nargs="+", default=list(FILES))
    ap.add_argument("--file", default=None, help="one file (the same as --files FILE)")
    ap.add_argument("--per-function", type=int, default=10,
                    help="sites drawn from each function (default 10; all where fewer)")
    ap.add_argument("--all", action="store_true", help="every site of every function")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sites", default=None,
                    help="comma-separated site numbers of the one file to test")
    ap.add_argument("--functions", default=None,
                    help="comma-separated function names: only their sites")
    ap.add_argument("--skip-functions", default=None,
                    help="comma-separated function names whose sites are not run")
    ap.add_argument("--part", default=None, metavar="I/N",
                    help="run only the I-th of N equal parts of the list")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=2400.0,
                    help="seconds a mutant's whole run may take (then: killed, timed out); "
                         "a survivor runs the whole fast selection, up to about 1100 s with "
                         "both cores busy, so a lower limit counts slow survivors as killed")
    ap.add_argument("--test-timeout", type=float, default=300.0,
                    help="seconds one test may take (a mutated loop that never ends: "
                         "killed by that test); 0: no limit (the longest unmutated test "
                         "takes about 40 s, a first compile of the loop about 100 s)")
    ap.add_argument("--journal", type=Path, default=ROOT / "tools" / "kernel_mutants.jsonl",
                    help="results so far (committed, so that a later session goes on)")
    ap.add_argument("--list", action="store_true", help="print the plan; run nothing")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip the check that the unmutated copy passes")
    ap.add_argument("--report", action="store_true", help="scores from the journal; run nothing")
    ap.add_argument("--rerun-survivors", action="store_true",
                    help="run the planned sites that survived again (after a test was added), "
                         "less those docs/mutation-equivalents.md explains")
    ap.add_argument("--cold", action="store_true",
                    help="compile every kernel afresh for each mutant (no warm cache)")
    args = ap.parse_args()
    files = [args.file] if args.file else args.files
    journal = Journal(args.journal)
    if args.report:
        migrate(journal, files)
        return report(journal, files)
    only = None
    if args.sites:
        if len(files) != 1:
            raise SystemExit("--sites needs a single --file")
        only = sorted(int(v) for v in args.sites.split(","))
    migrate(journal, files)
    plan = _plan(files, None if args.all else args.per_function, args.seed, only,
                 journal.read())
    if args.functions:
        keep = set(args.functions.split(","))
        plan = [p for p in plan if p[4] in keep]
    if args.skip_functions:
        skip = set(args.skip_functions.split(","))
        plan = [p for p in plan if p[4] not in skip]
    if args.part:
        i, n = (int(v) for v in args.part.split("/"))
        if not 1 <= i <= n:
            raise SystemExit(f"--part: expected I/N with 1 <= I <= N, got {args.part}")
        plan = plan[i - 1::n]
    latest = {_key(e): e for e in journal.read()}
    # a survivor explained as equivalent in docs/mutation-equivalents.md is not run again
    explained = _explained() if args.rerun_survivors else set()
    done = {k for k, e in latest.items() if e["killed"] or not args.rerun_survivors
            or site_name(e["file"], e["function"], e["what"]) in explained}
    todo = [p for p in plan if (p[4], p[5], p[6]) not in done]
    print(f"{len(plan)} mutants planned in {len(files)} files, {len(plan) - len(todo)} already "
          f"in {args.journal}, {len(todo)} to run", flush=True)
    if args.list:
        for rel, _, tree, k, fn, _, _ in plan:
            print(f"  {rel}:{k:<4} {site_name(rel, fn, _mutate(tree, k)[1])}")
        return 0

    base = Path(tempfile.mkdtemp(prefix="kernel-mutants-"))
    free = []
    for w in range(args.workers):
        d = base / f"w{w}"
        d.mkdir()
        _copy_repo(d)
        free.append(d)
    if todo and not args.cold:
        t0 = time.perf_counter()
        with ThreadPoolExecutor(args.workers) as pool:
            list(pool.map(_warm_cache, free))
        print(f"warm caches compiled ({time.perf_counter() - t0:.0f} s)", flush=True)
    lock = threading.Lock()
    timings = args.journal.with_suffix(".durations.json")
    if todo and not args.no_baseline:
        # the unmutated copy must pass, or every mutant would count as killed; its run
        # measures each test, for the order
        t0 = time.perf_counter()
        r = _pytest(free[0], args.timeout, durations_out=base / "durations.json")
        if r.returncode != 0:
            shutil.rmtree(base, ignore_errors=True)
            print(f"the unmutated copy fails its tests ({_first_failure(r.stdout)}): "
                  "nothing is run", file=sys.stderr)
            return 2
        shutil.copyfile(base / "durations.json", timings)
        print(f"baseline: the unmutated copy passes ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    durations = json.loads(timings.read_text()) if timings.is_file() else {}

    def run(item):
        rel, text, tree, k, fn, fn_sha, local = item
        with lock:
            d = free.pop()
        t0 = time.perf_counter()
        try:
            src, what = _mutate(tree, k)
            (d / rel).write_text(src)
            # a survivor run again: the older tests let it pass already, the new ones first
            again = args.rerun_survivors and (fn, fn_sha, local) in latest
            order = _order(durations, [e for e in journal.read() if e["killed"]], rel, fn,
                           new_first=again)
            try:
                r = _pytest(d, args.timeout, order,
                            stale=None if args.cold else stale_modules(rel),
                            test_timeout=args.test_timeout)
                killed = r.returncode != 0
                hung = _timed_out_test(d) if r.returncode == 124 else None
                how = (f"test timed out: {hung}" if hung else
                       f"tests failed: {_first_failure(r.stdout)}" if killed else "survived")
            except subprocess.TimeoutExpired:
                killed, how = True, "timed out"
            (d / rel).write_text(text)
            entry = {"file": rel, "function": fn, "fn_sha": fn_sha, "local": local, "site": k,
                     "what": what,
                     "killed": killed, "how": how, "older_first": not again,
                     "seconds": round(time.perf_counter() - t0, 1)}
            journal.append(entry)
            return entry
        finally:
            with lock:
                free.append(d)

    try:
        with ThreadPoolExecutor(args.workers) as pool:
            for e in pool.map(run, todo):
                print(f"  {e['file']}:{e['site']:<4} {site_name(e['file'], e['function'], e['what'])}"
                      f"  {e['how']} ({e['seconds']:.0f} s)", flush=True)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    print()
    return report(journal, files)


if __name__ == "__main__":
    sys.exit(main())
