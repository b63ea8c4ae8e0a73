"""The package's plan holds: no import circles, nothing imported from a higher floor, the
engine free of the rest of armftc (``tools/architecture.py``), and the checker itself finds
a circle, a lazy import and a wide function when one is there; no public function takes more
than 12 parameters (``simulate``'s sampling, rows kept and thresholds travel as one
``RunOptions``)."""

import importlib.util
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "architecture.py"


def _tool():
    spec = importlib.util.spec_from_file_location("architecture_tool", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_package_keeps_its_plan():
    p = subprocess.run([sys.executable, str(TOOL)], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 circles, 0 upward" in p.stdout
    assert "engine imports outside armftc.engine: none" in p.stdout
    assert "functions over 120 lines (outside the engine): 0" in p.stdout
    assert "public functions with more than 12 parameters: 0" in p.stdout


def test_the_checker_finds_circles_lazy_imports_and_wide_functions(tmp_path, monkeypatch):
    arch = _tool()
    pkg = tmp_path / "armftc"
    (pkg / "engine").mkdir(parents=True)
    (pkg / "sim").mkdir()
    for d in (pkg, pkg / "engine", pkg / "sim"):
        (d / "__init__.py").write_text("")
    # the engine reaches up into sim inside a function: a lazy import is still an arrow
    (pkg / "engine" / "loop.py").write_text(textwrap.dedent("""
        def run():
            from armftc.sim import runner
            return runner
    """))
    (pkg / "sim" / "runner.py").write_text(textwrap.dedent("""
        from ..engine import loop

        def simulate(a, b, c, d, e, f, g, *, h=1):
            return loop
    """))
    monkeypatch.setattr(arch, "ROOT", tmp_path)
    files = sorted(pkg.rglob("*.py"))
    modules = {arch.module_name(f) for f in files}
    graph = {arch.module_name(f): arch.imports_of(f, modules) for f in files}
    assert graph["armftc.engine.loop"] == {"armftc.sim.runner"}
    assert graph["armftc.sim.runner"] == {"armftc.engine.loop"}
    assert arch.circles(graph) == [["armftc.engine.loop", "armftc.sim.runner"]]
    assert arch.floor_of("armftc.engine.loop") < arch.floor_of("armftc.sim.runner")
    assert arch.wide_public_functions(pkg / "sim" / "runner.py") == []
    assert arch.wide_public_functions(pkg / "engine" / "loop.py") == []
    # thirteen parameters break the limit, keyword-only ones counted
    (pkg / "sim" / "wide.py").write_text(
        "def run(a, b, c, *, d, e, f, g, h, i, j, k, l, m=1):\n    pass\n"
        "def _private(a, b, c, d, e, f, g, h, i, j, k, l, m):\n    pass\n")
    assert arch.wide_public_functions(pkg / "sim" / "wide.py") == [
        ("armftc.sim.wide.run", 13, 3)]
