"""Robust gain tuning: search a controller's gains against a campaign's uncertain vehicles
with CMA-ES, then validate the best gains on vehicles the search never saw.

    armftc-tune scenarios/campaigns/tune_armftc.toml --out tune_armftc
    armftc-tune SPEC.toml --evaluations 48 --no-validate      # a quick search only
    armftc-tune SPEC.toml --threads 2 --workers 2

(``python scenarios/tune.py`` is the same command.) The same command again resumes a tuning
that was interrupted, from its last finished generation; a finished one is reported again.
The output folder holds best_gains.toml (for ``helix.py --gains``, ``compare.py --gains``
and campaign specs), evaluations.parquet, convergence.png, summary.md and best_vs_start.rrd
(docs/tuning.md).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import textwrap
from pathlib import Path

from armftc.apps.cli import first_paragraph, positive_int, prog_name, run_main


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(
        prog=prog_name("armftc-tune"),
        description=textwrap.fill(first_paragraph(__doc__), 88),
        epilog="examples:\n" + __doc__.split("\n\n")[1],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", type=Path, help="tune spec (TOML: a campaign plus a [tune] table)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: tune-<name>)")
    p.add_argument("--threads", type=positive_int, default=None,
                   help="threads of each generation's batch (default: all cores)")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="processes of the validation campaigns (default: all cores)")
    p.add_argument("--evaluations", type=positive_int, default=None,
                   help="override the spec's budget of candidates")
    p.add_argument("--no-validate", action="store_true",
                   help="search only: no validation campaigns, no recording")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)

    from armftc.apps.warmup import compile_notice
    from armftc.outputs import check_output_dir
    from armftc.tune.spec import TuneSpec, load_tune_spec

    spec = load_tune_spec(args.spec)
    if args.evaluations is not None:
        raw = dict(spec.raw)
        raw["tune"] = {**raw["tune"], "evaluations": args.evaluations}
        spec = TuneSpec.from_dict(raw)
    out = args.out if args.out is not None else Path(f"tune-{spec.campaign.name}")
    check_output_dir(out, "--out")
    compile_notice()
    from armftc.tune.run import tune
    command = "armftc-tune " + " ".join(shlex.quote(a) for a in argv)
    try:
        result = tune(spec, out, threads=args.threads, workers=args.workers,
                      validate=not args.no_validate, progress=not args.quiet,
                      command=command, log=lambda text: print(text, flush=True))
    except KeyboardInterrupt:
        print(f"{prog_name('armftc-tune')}: interrupted; the finished generations are kept "
              f"in {out}: the same command resumes", file=sys.stderr)
        return 130
    t = result.timing
    if t.get("wall_s"):
        outside = 1.0 - t["batch_s"] / t["wall_s"]
        print(f"evaluation wall time {t['wall_s']:.1f} s, {100 * outside:.1f} % of it outside "
              f"the simulation batches")
    print(f"best gains: {out / 'best_gains.toml'}\nsummary:    {out / 'summary.md'}")
    if not args.no_validate:
        print(f"recording:  {out / 'best_vs_start.rrd'}   (rerun {out / 'best_vs_start.rrd'})")
    return 0


def cli() -> None:
    """Console entry point ``armftc-tune``."""
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(run_main(main))


if __name__ == "__main__":
    cli()
