"""The kernel mutation tool's warm cache (``tools/sample_kernel_mutants.py``): a mutant must
recompile every cached kernel that could have compiled the mutated code in (else a stale
caller would fly the unmutated code and the mutant would falsely survive), and may keep the
rest."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "sample_kernel_mutants.py"


@pytest.fixture(scope="module")
def tool():
    import sys
    sys.path.insert(0, str(TOOL.parent))      # the tool imports tools/architecture.py
    try:
        spec = importlib.util.spec_from_file_location("kernel_mutants_tool", TOOL)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.path.remove(str(TOOL.parent))


def test_a_mutant_recompiles_its_module_and_every_caller_above_it(tool):
    # effects calls allocate, loop calls effects, lockstep calls loop: all recompile; the
    # plant steps, the laws and the signals cannot reach the allocation
    assert tool.stale_modules("armftc/engine/allocation.py") == {
        "allocation", "effects", "loop", "lockstep"}
    # signals is reached through kernels' re-export by everything that uses kernels
    assert {"model4", "mujoco_step", "laws", "kernels", "effects", "loop", "lockstep"} \
        <= tool.stale_modules("armftc/engine/signals.py")
    # the closed loop and the lockstep engine both rebuild their vehicles from the tables
    assert tool.stale_modules("armftc/engine/packed.py") == {"packed", "loop", "lockstep"}
    assert tool.stale_modules("armftc/engine/lockstep.py") == {"lockstep"}
    assert "allocation" not in tool.stale_modules("armftc/engine/effects.py")


def test_the_seeded_cache_keeps_only_the_modules_the_mutant_cannot_reach(tool, tmp_path):
    warm = tmp_path / ".numba-warm" / "engine_0123"
    warm.mkdir(parents=True)
    names = ["loop.advance-10.py311.nbi", "loop.advance-10.py311.1.nbc",
             "lockstep.hold_many-3.py311.nbi", "mujoco_step.drag-32.py311.nbi",
             "mujoco_step.drag-32.py311.1.nbc", "laws.rise_law-80.py311.nbi"]
    for n in names:
        (warm / n).write_bytes(b"x")
    (tmp_path / ".numba").mkdir()
    (tmp_path / ".numba" / "left-from-the-last-mutant.nbi").write_bytes(b"y")
    tool._seed_cache(tmp_path, {"loop", "lockstep"})
    kept = sorted(p.name for p in (tmp_path / ".numba").rglob("*") if p.is_file())
    assert kept == ["laws.rise_law-80.py311.nbi", "mujoco_step.drag-32.py311.1.nbc",
                    "mujoco_step.drag-32.py311.nbi"]
    assert sorted(p.name for p in warm.iterdir()) == sorted(names)   # the snapshot stays


def test_a_test_that_runs_past_its_limit_ends_the_run_and_is_named(tool, tmp_path):
    # a mutated loop that never ends must cost the per-test limit, not the whole run's, and
    # be reported as killed by the test that hung; a quick test before it is unaffected
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_spin.py").write_text(
        "import time\n\n"
        "def test_quick():\n    time.sleep(0.01)\n\n"
        "def test_spins():\n    while True:\n        time.sleep(0.05)\n")
    r = tool._pytest(tmp_path, timeout=120.0, stale=frozenset(), test_timeout=2.0)
    assert r.returncode == 124
    assert tool._timed_out_test(tmp_path) == "tests/test_spin.py::test_spins"
    assert "test_quick" not in (tool._timed_out_test(tmp_path) or "")
    # without a limit the same selection minus the spinner passes, and nothing is named
    (tmp_path / "tests" / "test_spin.py").write_text(
        "import time\n\ndef test_quick():\n    time.sleep(0.01)\n")
    r = tool._pytest(tmp_path, timeout=120.0, stale=frozenset(), test_timeout=2.0)
    assert r.returncode == 0 and tool._timed_out_test(tmp_path) is None
    assert tool._killer({"how": "test timed out: tests/a.py::b"}) == "tests/a.py::b"
    assert tool._killer({"how": "tests failed: tests/a.py::b"}) == "tests/a.py::b"


@pytest.mark.parametrize("new_first", [False, True])
def test_the_new_tests_run_last_unless_a_survivor_is_run_again(tool, tmp_path, new_first):
    # the first failure names the test that ran first: the older file's (the score before
    # the new tests is read off it), or for a survivor run again the new file's, since the
    # older tests have already let it pass
    (tmp_path / "tests").mkdir()
    for name in ("test_aaa_older.py", "test_mutant_holes.py"):
        (tmp_path / "tests" / name).write_text("def test_fails():\n    assert False\n")
    assert "tests/test_mutant_holes.py" in tool.NEW_TESTS
    order = tool._order({}, [], "armftc/engine/effects.py", "sense", new_first=new_first)
    r = tool._pytest(tmp_path, timeout=120.0, order=order, stale=frozenset())
    assert r.returncode == 1
    first = "tests/test_mutant_holes.py" if new_first else "tests/test_aaa_older.py"
    assert tool._first_failure(r.stdout) == first + "::test_fails"


def test_a_killer_added_after_the_durations_were_measured_still_runs_first(tool, tmp_path):
    # the durations come from the last baseline run; a test written since (the one that
    # killed this function's last survivors) must not wait behind every measured test
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_a.py").write_text(
        "def test_measured():\n    assert False\n\ndef test_added():\n    assert False\n")
    durations = {"tests/test_a.py::test_measured": 0.01}
    kill = {"file": "armftc/engine/lockstep.py", "function": "advance_many", "killed": True,
            "how": "tests failed: tests/test_a.py::test_added"}
    order = tool._order(durations, [kill], "armftc/engine/lockstep.py", "advance_many")
    r = tool._pytest(tmp_path, timeout=120.0, order=order, stale=frozenset())
    assert r.returncode == 1
    assert tool._first_failure(r.stdout) == "tests/test_a.py::test_added"
    # with no kills to go on, the measured test keeps its place before the unknown one,
    # but a survivor run again has passed the measured tests already: the unknown first
    for again, first in ((False, "test_measured"), (True, "test_added")):
        order = tool._order(durations, [], "armftc/engine/lockstep.py", "advance_many",
                            new_first=again)
        r = tool._pytest(tmp_path, timeout=120.0, order=order, stale=frozenset())
        assert tool._first_failure(r.stdout) == "tests/test_a.py::" + first
