"""Make the golden trajectories: the paper's 60 s helix flown by the numpy implementation
that the compiled engine replaced, as it stood at one commit.

    python tests/golden/make_golden.py COMMIT      # writes tests/golden/helix.npz

The frozen implementation (``tests/previous`` at COMMIT, with the ``armftc`` modules it
imported at COMMIT: parameters, vehicle models, errors, metrics) is extracted from git into
a temporary folder with ``git archive`` and run from there, so the files can be made again
from the repository's history alone, whatever the package has become since. For every plant
and controller it records the 60 s run every ``EVERY`` control steps (0.1 s), its metrics,
its outcome (with the capsize time of the runs that roll over), and a 5 s run's metrics;
beside them the commit, and the MuJoCo, numpy and Python it ran on.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = HERE / "helix.npz"
PLANTS = ("simplified", "mujoco-4dof", "mujoco")
CONTROLLERS = ("known", "armftc", "rise")
#: control steps between kept rows (dt = 1 ms: every 0.1 s)
EVERY = 100
FIELDS = ("t", "eta", "eta_dot", "nu", "quat", "tau_cmd", "tau_applied")

_DRIVER = r'''
import json, sys
import numpy as np
import mujoco
from previous import (controllers_armftc, controllers_rise, disturbances, plants_mujoco,
                      plants_simplified, references, runner)
from armftc.outcome import classify

PLANTS, CONTROLLERS, EVERY, FIELDS = json.loads(sys.argv[1])
out, meta = {}, {"mujoco": mujoco.__version__, "numpy": np.__version__,
                 "python": sys.version.split()[0], "every": EVERY}
for plant in PLANTS:
    for controller in CONTROLLERS:
        for duration in (5.0, 60.0):
            p = (plants_simplified.SimplifiedPlant() if plant == "simplified"
                 else plants_mujoco.MujocoPlant(dof=4 if plant == "mujoco-4dof" else 6))
            c = {"known": controllers_armftc.KnownParameterFTC,
                 "armftc": controllers_armftc.ARMFTC, "rise": controllers_rise.RISE}[controller]()
            r = runner.simulate(p, c, references.Helix(), duration,
                                disturbance=disturbances.PaperDisturbance(), eta0=(0, 1, 0, 0))
            key = f"{plant}/{controller}"
            m = {k: np.asarray(r.metrics[k], dtype=float).tolist() for k in ("rms_error", "max_abs_error", "control_effort",
                                           "rms_error_tail")}
            meta[f"{key}/metrics{int(duration)}"] = m
            if duration == 60.0:
                for f in FIELDS:
                    out[f"{key}/{f}"] = np.asarray(getattr(r, f))[:r.n:EVERY]
                o = classify(r)
                meta[f"{key}/outcome"] = {"kind": o.kind,
                                          "t": None if o.t is None else float(o.t)}
            print(key, duration, flush=True)
np.savez_compressed(sys.argv[2], meta=np.array(json.dumps(meta)), **out)
'''


def main() -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("commit", help="a commit that holds tests/previous")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    sha = subprocess.run(["git", "rev-parse", "--verify", f"{args.commit}^{{commit}}"],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="golden-"))
    try:
        tar = subprocess.run(["git", "archive", sha, "armftc", "models", "tests/previous"],
                             cwd=ROOT, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=tar, check=True)
        # that commit's MJCF files as its package data (armftc.models), without installing it
        shutil.copytree(tmp / "models", tmp / "armftc" / "models", dirs_exist_ok=True)
        env = dict(os.environ, PYTHONPATH=f"{tmp}{os.pathsep}{tmp / 'tests'}",
                   NUMBA_CACHE_DIR=str(tmp / ".numba"))
        raw = tmp / "out.npz"
        subprocess.run([sys.executable, "-c", _DRIVER,
                        json.dumps([PLANTS, CONTROLLERS, EVERY, FIELDS]), str(raw)],
                       cwd=tmp, env=env, check=True)
        import numpy as np
        with np.load(raw) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(str(data.pop("meta")))
        meta["commit"] = sha
        np.savez_compressed(args.out, meta=np.array(json.dumps(meta, sort_keys=True)), **data)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"wrote {args.out} from {sha} (mujoco {meta['mujoco']}, numpy {meta['numpy']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
