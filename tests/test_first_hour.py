"""A new user's first hour (issue 17): every output path is checked before anything runs,
nothing half written ever replaces an existing file (real read-only folders, /proc, a real
full disk, Ctrl-C, a crash), campaigns' own files are left alone, the engine says when it
compiles, help and error messages say the right thing, and the declared dependency ranges
are the ones the code checks."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from armftc.outputs import Outputs, check_output_dir, check_output_file, replacing, write_text

ROOT = Path(__file__).resolve().parent.parent
SCEN = ROOT / "scenarios"
TINY = {"name": "tiny", "seed": 3, "draws": 2, "duration": 0.3,
        "grid": {"plant": ["simplified"], "controller": ["known", "rise"]},
        "uncertainty": {"mass": {"relative": 0.2}}}


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _run(script, *args, cwd, prefix=(), timeout=600):
    cmd = [*prefix, sys.executable, str(SCEN / script), *map(str, args)]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def _one_line_error(r, needle: str) -> str:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1, r.stderr
    assert needle in lines[0], lines[0]
    return lines[0]


def _left_over(folder: Path) -> list[str]:
    """Temporary files of armftc.outputs still lying in ``folder``."""
    return sorted(p.name for p in folder.iterdir() if ".tmp" in p.name)


# ----------------------------------------------------------------------------- real folders
def _mount_prefix(folder: Path, options: str) -> list[str] | None:
    """The command prefix that runs a program with a fresh tmpfs mounted on ``folder`` in a
    private mount namespace (``unshare -m``), or None where that is not allowed."""
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return None
    prefix = ["unshare", "-m", "sh", "-c",
              f'mount -t tmpfs -o {options} tmpfs "$0" && exec "$@"', str(folder)]
    probe = subprocess.run([*prefix, "true"], capture_output=True, timeout=30)
    return prefix if probe.returncode == 0 else None


@pytest.fixture
def read_only(tmp_path):
    """(folder, prefix): a folder that the program run behind ``prefix`` cannot write in,
    whoever runs the tests (root passes every permission bit, so as root it is a read-only
    mount in a private namespace)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
        yield ro, []
        ro.chmod(0o755)
        return
    prefix = _mount_prefix(ro, "ro")
    if prefix is None:
        _skip("running as root without mount namespaces: no read-only folder to test")
    yield ro, prefix


def _skip(reason: str) -> None:
    """Skip, except in CI (ARMFTC_REQUIRE_NAMESPACES=1), where the machine allows it."""
    if os.environ.get("ARMFTC_REQUIRE_NAMESPACES") == "1":
        pytest.fail(f"ARMFTC_REQUIRE_NAMESPACES=1 but {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """A finished four-run campaign, made by the command itself, with its printed output."""
    work = tmp_path_factory.mktemp("campaign")
    (work / "tiny.toml").write_text(_toml(TINY))
    r = _run("robustness.py", "tiny.toml", "--out", "tiny", "--workers", "0", "--quiet",
             cwd=work)
    assert r.returncode == 0, r.stderr
    return work, work / "tiny", r.stdout


def _toml(d: dict, prefix: str = "") -> str:
    simple = {k: v for k, v in d.items() if not isinstance(v, dict)}
    out = [f"{k} = {json.dumps(v)}" for k, v in simple.items()]
    for k, v in d.items():
        if isinstance(v, dict):
            name = f"{prefix}{k}"
            if all(isinstance(x, dict) for x in v.values()):
                out.append(_toml(v, prefix=f"{name}."))
            else:
                out.append(f"[{name}]\n" + _toml(v))
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------------------- the library
def test_check_output_file_refuses_what_cannot_be_a_new_file(tmp_path):
    """A directory, a missing folder, a file used as a folder, /proc, a wrong suffix: each one
    ValueError naming the option; a plain new or existing file passes, and the check leaves
    nothing behind."""
    (tmp_path / "a_file").write_text("x")
    cases = [(tmp_path, "is a directory"), (tmp_path / "nope" / "x.json", "does not exist"),
             (tmp_path / "a_file" / "x.json", "is not a folder"),
             (Path("/proc/armftc.json"), "cannot write in folder '/proc'")]
    for path, needle in cases:
        with pytest.raises(ValueError, match=re.escape(needle)) as exc:
            check_output_file(path, "--metrics")
        assert str(exc.value).startswith(f"--metrics {str(path)!r}") and "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="ending in .mp4"):
        check_output_file(tmp_path / "v.avi", "--video", suffix=".mp4")
    assert check_output_file(tmp_path / "new.json", "--metrics") == tmp_path / "new.json"
    assert check_output_file(tmp_path / "a_file", "--metrics") == tmp_path / "a_file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_check_output_dir(tmp_path):
    (tmp_path / "f").write_text("x")
    assert check_output_dir(tmp_path / "new", "--out") == tmp_path / "new"
    assert not (tmp_path / "new").exists()          # created only when there is output
    assert check_output_dir(tmp_path, "--out") == tmp_path
    for path, needle in ((tmp_path / "f", "is a file"), (tmp_path / "x" / "y", "does not exist"),
                         (Path("/proc/armftc"), "cannot write")):
        with pytest.raises(ValueError, match=needle):
            check_output_dir(path, "--out")


@pytest.mark.parametrize("fault", [RuntimeError("disk on fire"), KeyboardInterrupt()],
                         ids=["crash", "ctrl-c"])
def test_a_fault_while_writing_leaves_every_existing_file_whole(tmp_path, fault):
    """Two outputs written together; the fault strikes after the first is complete and while
    the second is half written: both old files are still there, byte for byte, and no
    temporary file is left."""
    a, b = tmp_path / "metrics.json", tmp_path / "run.rrd"
    a.write_text("old metrics")
    b.write_bytes(b"old recording" * 1000)
    before = _sha(a), _sha(b)
    with pytest.raises(type(fault)):
        with Outputs() as out:
            out.add(a).write_text("new metrics")
            with open(out.add(b), "wb") as f:
                f.write(b"new rec")
                raise fault
    assert (_sha(a), _sha(b)) == before
    assert _left_over(tmp_path) == []


def test_outputs_commit_all_at_once_with_the_modes_of_a_plain_write(tmp_path):
    old = tmp_path / "old.txt"
    old.write_text("old")
    old.chmod(0o640)
    with Outputs() as out:
        out.add(old).write_text("new")
        out.add(tmp_path / "new.txt").write_text("fresh")
        assert old.read_text() == "old"              # nothing in place before the end
        out.add(tmp_path / "never.txt")              # a writer that wrote nothing
    assert old.read_text() == "new" and (tmp_path / "new.txt").read_text() == "fresh"
    assert oct(old.stat().st_mode & 0o777) == oct(0o640)   # the replaced file keeps its mode
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o666 & ~umask
    assert not (tmp_path / "never.txt").exists() and _left_over(tmp_path) == []
    assert out.written == [old, tmp_path / "new.txt"]
    write_text(tmp_path / "w.txt", "w")
    with replacing(tmp_path / "w.txt") as tmp:
        tmp.write_text("w2")
    assert (tmp_path / "w.txt").read_text() == "w2"


def test_abort_keeps_a_partial_file_under_another_name(tmp_path):
    t = tmp_path / "helix.rrd"
    t.write_bytes(b"old")
    out = Outputs()
    out.add(t).write_bytes(b"partial")
    kept = out.abort(keep={t: tmp_path / "helix.partial.rrd"})
    assert kept == {t: tmp_path / "helix.partial.rrd"}
    assert t.read_bytes() == b"old" and (tmp_path / "helix.partial.rrd").read_bytes() == b"partial"
    assert _left_over(tmp_path) == []


# ----------------------------------------------------------------------------- helix.py
@pytest.mark.slow
@pytest.mark.parametrize("option, where, needle", [
    ("--metrics", "/proc/x.json", "cannot write in folder '/proc'"),
    ("--metrics", "DIR", "is a directory"),
    ("--metrics", "RO/m.json", "cannot write in folder"),
    ("--video", "RO/v.mp4", "cannot write in folder"),
    ("--save", "RO/h.rrd", "cannot write in folder"),
    ("--save", "missing/h.rrd", "does not exist"),
    ("--video", "/proc/v.mp4", "cannot write in folder '/proc'"),
    ("--metrics", "helix.rrd", "--save and --metrics name the same file"),
])
def test_helix_checks_every_output_before_it_runs(tmp_path, read_only, option, where,
                                                  needle):
    """Issue 17, finding 2: an unwritable --metrics or --video used to run the whole
    simulation, overwrite helix.rrd, then crash. Now: one line naming the option, exit 2,
    nothing run, helix.rrd untouched."""
    ro, prefix = read_only
    existing = tmp_path / "helix.rrd"
    existing.write_bytes(os.urandom(4096))
    before = _sha(existing)
    path = where.replace("RO", str(ro)).replace("DIR", str(tmp_path))
    extra = [] if option == "--video" else ["--no-render"]
    r = _run("helix.py", "--duration", "2", "--quiet", *extra, option, path, cwd=tmp_path,
             prefix=prefix)
    assert r.returncode == 2, (r.stdout, r.stderr)
    line = _one_line_error(r, needle)
    assert option in line
    assert "helix:" not in r.stdout                 # nothing simulated
    assert _sha(existing) == before and _left_over(tmp_path) == []


@pytest.mark.slow
def test_a_full_disk_while_recording_leaves_the_old_recording(tmp_path):
    """A real full disk: helix.rrd lies on a 256 kB tmpfs and the new run needs more. The
    write fails while the run goes on; at the end: one line, exit 1, the old recording
    whole, no temporary and no partial file."""
    disk = tmp_path / "disk"
    disk.mkdir()
    prefix = _mount_prefix(disk, "size=256k") if os.geteuid() == 0 else None
    if prefix is None:
        _skip("needs root and mount namespaces for a small tmpfs")
    old = os.urandom(50_000)
    (tmp_path / "old.rrd").write_bytes(old)
    # inside the namespace: put the old recording on the small disk, run, report what is left
    driver = tmp_path / "driver.py"
    driver.write_text(textwrap.dedent(f"""
        import hashlib, json, shutil, subprocess, sys, os
        disk = {str(disk)!r}
        shutil.copy({str(tmp_path / 'old.rrd')!r}, disk + "/helix.rrd")
        r = subprocess.run([sys.executable, {str(SCEN / 'helix.py')!r}, "--plant", "mujoco",
                            "--duration", "10", "--no-render", "--quiet", "--decimation", "1"],
                           cwd=disk, capture_output=True, text=True)
        json.dump({{"rc": r.returncode, "stderr": r.stderr, "stdout": r.stdout,
                   "files": sorted(os.listdir(disk)),
                   "sha": hashlib.sha256(open(disk + "/helix.rrd", "rb").read()).hexdigest()}},
                  open({str(tmp_path / 'report.json')!r}, "w"))
    """))
    subprocess.run([*prefix, sys.executable, str(driver)], cwd=tmp_path, timeout=600, check=True)
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["rc"] == 1, rep
    errors = [ln for ln in rep["stderr"].splitlines() if "error:" in ln]
    assert len(errors) == 1 and "helix.rrd" in errors[0], rep["stderr"]
    assert "Traceback" not in rep["stderr"]
    assert rep["sha"] == hashlib.sha256(old).hexdigest()
    assert rep["files"] == ["helix.rrd"]


@pytest.mark.slow
def test_a_crash_in_the_controller_keeps_the_old_recording_and_the_partial_one(tmp_path):
    """A user's controller that raises half-way: the old helix.rrd stays, the run up to the
    crash is in helix.partial.rrd, readable, and the error is reported."""
    from armftc.viz.recording import read_recording

    (tmp_path / "boom.py").write_text(
        "class Boom:\n"
        "    name = 'boom'\n"
        "    def reset(self): pass\n"
        "    def __call__(self, t, state, ref):\n"
        "        if t >= 0.25:\n"
        "            raise RuntimeError('controller bug')\n"
        "        return 300 * (ref.eta - state.eta)\n")
    (tmp_path / "helix.rrd").write_bytes(b"the earlier run")
    r = _run("helix.py", "--plant", "simplified", "--controller", "./boom.py:Boom",
             "--duration", "1", "--no-render", "--quiet", cwd=tmp_path)
    assert r.returncode == 1
    assert "controller bug" in r.stderr and "helix.partial.rrd" in r.stderr
    assert (tmp_path / "helix.rrd").read_bytes() == b"the earlier run"
    times = read_recording(tmp_path / "helix.partial.rrd")["error/x"]["times"]
    assert 0.2 <= times[-1] < 0.25
    assert _left_over(tmp_path) == []


@pytest.mark.slow
def test_the_readmes_own_controller_runs_as_printed(tmp_path):
    """The README's "your own controller" file, taken from README.md itself, flown by the
    command printed under it: its telemetry exists only after reset(), as a user writes it."""
    import re

    from armftc.viz.recording import read_recording

    readme = (ROOT / "README.md").read_text()
    code = next(b for b in re.findall(r"```python\n(.*?)```", readme, re.S)
                if b.startswith("# my_pd.py"))
    (tmp_path / "my_pd.py").write_text(code)
    assert "python scenarios/helix.py --controller ./my_pd.py:PD" in readme
    r = _run("helix.py", "--controller", "./my_pd.py:PD", "--duration", "0.5", "--no-render",
             "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    e = read_recording(tmp_path / "helix.rrd")["controller/e"]
    assert abs(e["times"][-1] - 0.49) < 1e-9 and e["rows"] == len(e["times"]) == 50


# ----------------------------------------------------------------------------- campaigns
@pytest.mark.slow
def test_record_worst_writes_a_new_file_and_leaves_the_campaign_recording(campaign):
    """Finding 3: ``record OUT --worst 1`` overwrote OUT/campaign.rrd (60 runs became 3)."""
    from armftc.viz.recording import read_recording

    work, out, _ = campaign
    own = _sha(out / "campaign.rrd")
    r = _run("robustness.py", "record", out, "--worst", "1", cwd=work)
    assert r.returncode == 0, r.stderr
    assert f"recording: {out / 'campaign-worst1.rrd'}" in r.stdout
    assert _sha(out / "campaign.rrd") == own
    worst = [k for k in read_recording(out / "campaign-worst1.rrd") if k.endswith("/path")]
    every = [k for k in read_recording(out / "campaign.rrd") if k.endswith("/path")]
    assert len(worst) == 1 and len(every) == 4          # 2 controllers x 2 draws


@pytest.mark.slow
@pytest.mark.parametrize("command", [
    ["record", "OUT", "--save", "RO/c.rrd"],
    ["replay", "OUT", "--run", "0", "--save", "RO/r.rrd"],
    ["tiny.toml", "--out", "RO/new", "--workers", "0"],
])
def test_campaign_commands_check_their_outputs_first(campaign, read_only, command):
    work, out, _ = campaign
    ro, prefix = read_only
    before = {p.name: _sha(p) for p in out.iterdir() if p.is_file()}
    args = [str(a).replace("OUT", str(out)).replace("RO", str(ro)) for a in command]
    r = _run("robustness.py", *args, cwd=work, prefix=prefix)
    assert r.returncode == 2, (r.stdout, r.stderr)
    _one_line_error(r, "cannot write in folder")
    assert {p.name: _sha(p) for p in out.iterdir() if p.is_file()} == before


@pytest.mark.slow
def test_compare_and_figures_check_their_outputs_first(tmp_path, read_only):
    ro, prefix = read_only
    r = _run("compare.py", "--duration", "0.2", "--plants", "simplified", "--json",
             ro / "grid.json", cwd=tmp_path, prefix=prefix)
    assert r.returncode == 2 and "vehicle" not in r.stdout
    assert "--json" in _one_line_error(r, "cannot write in folder")
    r = _run("paper_figures.py", "--duration", "0.2", "--out", ro / "figs", cwd=tmp_path,
             prefix=prefix)
    assert r.returncode == 2 and "done in" not in r.stdout
    assert "--out" in _one_line_error(r, "cannot write in folder")


@pytest.mark.slow
def test_the_printed_replay_hint_runs_as_printed(campaign):
    """Finding 6: the campaign printed ``robustness.py replay campaign-default --run N``,
    which is no command. Now it names the worst run and runs exactly as printed."""
    work, out, stdout = campaign
    hint = next(ln for ln in stdout.splitlines() if ln.startswith("replay the worst run:"))
    command = shlex.split(hint.split(":", 1)[1])
    assert command[:2] == ["python", str(SCEN / "robustness.py")]
    r = subprocess.run([sys.executable, *command[1:]], cwd=work, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "identical to the campaign's row" in r.stdout


# ----------------------------------------------------------------------------- messages
@pytest.mark.slow
@pytest.mark.parametrize("script, args, needle", [
    ("helix.py", ["--model", "PLAIN", "--no-render"], "XML_ERROR_PARSING_TEXT"),
    ("compare.py", ["--currents", "0.2,0"], "--currents: expected three finite numbers"),
    ("compare.py", ["--controllers", "nosuch"], "--controllers: unknown controller 'nosuch'"),
    ("robustness.py", ["replya", "x"],
     "unknown command 'replya'; expected one of replay, record, summary"),
    ("robustness.py", ["DIR"], "is a folder; expected a TOML file"),
])
def test_error_messages_keep_the_reason_and_name_the_option_typed(tmp_path, script, args,
                                                                  needle):
    """Finding 7: MuJoCo's reason was cut off, --currents was reported as --current, an
    unknown controller as 'campaign spec: grid.controller', a folder as 'no such file'."""
    (tmp_path / "plain.txt").write_text("just some text\n")
    args = [a.replace("PLAIN", str(tmp_path / "plain.txt")).replace("DIR", str(tmp_path))
            for a in args]
    r = _run(script, *args, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    _one_line_error(r, needle)


@pytest.mark.slow
@pytest.mark.parametrize("command", [
    ["scenarios/helix.py"], ["scenarios/compare.py"], ["scenarios/paper_figures.py"],
    ["scenarios/robustness.py"], ["scenarios/robustness.py", "replay"],
    ["scenarios/robustness.py", "record"], ["scenarios/robustness.py", "summary"],
    ["benchmarks/bench_engine.py"], ["benchmarks/bench_campaign.py"],
    ["benchmarks/bench_logging.py"], ["benchmarks/bench_plant_step.py"],
    ["-m", "armftc.apps.warmup"],
])
def test_help_texts_are_whole_sentences(command):
    """Finding 6: two --help texts ended mid-sentence. Each description paragraph must end
    a sentence; the campaign command's must list its subcommands."""
    target = command[0] if command[0] == "-m" else str(ROOT / command[0])
    r = subprocess.run([sys.executable, target, *command[1:], "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    paragraphs = r.stdout.split("\n\n")
    description = " ".join(paragraphs[1].split())
    assert description[-1] in ".?)", description
    if command == ["scenarios/robustness.py"]:
        for sub in ("replay", "record", "summary"):
            assert re.search(rf"^\s+{sub}\s+\w", r.stdout, re.M), r.stdout


# ----------------------------------------------------------------------------- the engine
def test_the_compile_notice_tells_a_cold_cache_from_a_warm_one(tmp_path):
    """Finding 4: the first run was silent for 40 s while numba compiled. is_cached reads
    numba's index: false before a cached kernel's first call in an empty cache, true after
    it in a new process; and compile_notice prints its one line only when cold."""
    (tmp_path / "k.py").write_text("import numba\n@numba.njit(cache=True)\n"
                                   "def f(x):\n    return 2 * x\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    script = ("import k; from armftc.apps.warmup import is_cached; "
              "print(is_cached(k.f)); k.f(1.0); print(is_cached(k.f))")
    first = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, timeout=120)
    second = subprocess.run([sys.executable, "-c", "import k; from armftc.apps.warmup "
                             "import is_cached; print(is_cached(k.f))"], env=env,
                            capture_output=True, text=True, timeout=120)
    assert first.stdout.split() == ["False", "True"], first.stderr
    assert second.stdout.split() == ["True"], second.stderr
    notice = subprocess.run(
        [sys.executable, "-c", "from armftc.apps.warmup import compile_notice; "
         "print(compile_notice())"], env=env, capture_output=True, text=True, timeout=120)
    assert notice.stdout.split() == ["True"], notice.stderr
    assert notice.stderr.strip().startswith("compiling the engine, once after installing")
    assert notice.stderr.count("\n") == 1


def test_mujoco_outside_the_supported_range_is_named_in_one_line():
    """A MuJoCo whose library lacks a function the kernels call: one ImportError line with
    the installed and the supported versions; one outside the tested range: a warning."""
    import types
    import warnings

    import mujoco

    from armftc.engine import _capi

    lib = types.SimpleNamespace(**{name: object() for name in _capi._FUNCTIONS})
    del lib.mj_fullM
    with pytest.raises(ImportError) as exc:
        _capi.check_mujoco("9.0.0", lib)
    msg = str(exc.value)
    assert "mj_fullM" in msg and "9.0.0" in msg and _capi.SUPPORTED_TEXT in msg
    assert "\n" not in msg
    lib.mj_fullM = object()
    with pytest.warns(RuntimeWarning, match=re.escape(_capi.SUPPORTED_TEXT)):
        _capi.check_mujoco("4.2.0", lib)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _capi.check_mujoco("4.1.0", lib)
        _capi.check_mujoco("4.0.1", lib)
        _capi.check_mujoco(mujoco.__version__, lib)   # the installed one is supported


def test_the_declared_ranges_are_the_checked_ones():
    """pyproject's mujoco range is the one the engine checks at import; every module a test
    skips without is installed by an extra ([test] or [cluster]), so docs/testing.md's skip count
    holds on `pip install -e ".[test]"`."""
    from armftc.engine import _capi

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    deps = {re.split(r"[<>=!~ ;]", d, 1)[0].lower(): d for d in project["dependencies"]}
    assert deps["mujoco"].replace(" ", "") == _capi.SUPPORTED_TEXT
    extras = {re.split(r"[<>=!~ ;\[]", d, 1)[0].lower()
              for group in project["optional-dependencies"].values() for d in group}
    skipped = set()
    for test in (ROOT / "tests").glob("test_*.py"):
        skipped |= set(re.findall(r'importorskip\("([\w.]+)"', test.read_text()))
    def norm(name):            # a module's name against a distribution's (PEP 503)
        return re.sub(r"[-_.]+", "-", name).lower()
    missing = {norm(m.split(".")[0]) for m in skipped} - {norm(e) for e in extras} \
        - {norm(d) for d in deps}
    assert not missing, f"tests skip without {missing}, which no extra installs"


def test_default_outputs_are_ignored_by_git():
    """Finding 8: ``python scenarios/robustness.py`` left campaign-default/ untracked."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    paths = ["campaign-default/manifest.json", "helix.rrd", "helix.partial.rrd",
             "figures/fig3_known.png", ".helix.123-abc.tmp.rrd"]
    r = subprocess.run(["git", "check-ignore", *paths], cwd=ROOT, capture_output=True,
                       text=True)
    assert sorted(r.stdout.split()) == sorted(paths)


@pytest.mark.slow
def test_warmup_leaves_both_laws_loops_cached():
    """``armftc-warmup`` runs every built-in law on every plant, so both cached loops hold
    code for this CPU afterwards (quick when the suite has compiled them already)."""
    from armftc.engine import loop as L
    from armftc.apps.warmup import is_cached

    r = subprocess.run([sys.executable, "-m", "armftc.apps.warmup", "--quiet"], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert "the engine is compiled and cached" in r.stdout
    assert is_cached(L.closed_loop_armftc) is True and is_cached(L.closed_loop_rise) is True
