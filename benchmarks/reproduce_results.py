"""Rerun the experiments behind RESULTS.md's tables with the released code, and report them.

    .venv/bin/python benchmarks/reproduce_results.py                       # every experiment, 10 seeds
    .venv/bin/python benchmarks/reproduce_results.py --only table4 ablations --seeds 0 1 2
    .venv/bin/python benchmarks/reproduce_results.py --out runs/reproduce --jobs 2 -- frames=5000
    .venv/bin/python benchmarks/reproduce_results.py --dry-run            # print the commands only

One command per experiment of ``conf/experiment/`` (``EXPERIMENTS``: Table 4, the noise/tau change,
the obstacles and map-size presets, CPER-MADDPG, the ablations), each a Hydra multirun of the
release's defaults with the seeds replaced by ``--seeds``::

    python -m usv_torchrl.train -m +experiment=NAME seed=0,1,...,9 hydra.sweep.dir=OUT/NAME \
        hydra/launcher=joblib hydra.launcher.n_jobs=JOBS threads=1 progress=false [overrides]

then ``usv_torchrl.report`` on ``OUT/NAME`` (``OUT/NAME/report``: mean, std, 95% bootstrap interval
over seeds and the per-seed values; ``docs/experiments.md``) and the report's table on stdout. An
experiment whose report is already there is not run again (``--force`` reruns it), so an
interrupted reproduction continues with the next one. The default learner's own table (RESULTS.md
"A learner that drives") is ``benchmarks/learner_targets.py``; the generalist's held-out table is
``benchmarks/generalist_suite.py``.

Cost on the 2-core VM: a paper_20x20 run is about 2 minutes on one core, so 10 seeds of every
experiment (190 runs) is over 3 hours with 2 jobs: run it on a bigger machine with ``--jobs`` up
to its cores, or one experiment at a time.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_torchrl.report import build_report  # noqa: E402

#: The experiments of RESULTS.md, in its order (``conf/experiment/<name>.yaml``).
EXPERIMENTS = ("table4", "cper", "noise_tau", "obstacles", "map_sizes", "ablations")


#: What every experiment leaves out of its runs' subdir names (``conf/experiment/*.yaml``).
SUBDIR_EXCLUDES = ("experiment", "resume", "progress", "threads")


def train_command(experiment: str, seeds: list[int], out: Path, jobs: int, overrides: list[str]) -> list[str]:
    """The multirun of ``experiment`` over ``seeds`` into ``out`` (its ``hydra.sweep.dir``).

    The overrides common to every run stay out of the subdir names (they would only repeat, and a
    name over 255 bytes cannot be created): each subdir names what the experiment sweeps."""
    common = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    excludes = ",".join(dict.fromkeys([*SUBDIR_EXCLUDES, *common]))
    cmd = [sys.executable, "-m", "usv_torchrl.train", "-m", f"+experiment={experiment}",
           "seed=" + ",".join(str(s) for s in seeds), f"hydra.sweep.dir={out}", "threads=1", "progress=false",
           f"hydra.job.config.override_dirname.exclude_keys=[{excludes}]"]
    if jobs > 1:
        cmd += ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}"]
    return cmd + list(overrides)


def report_table(report_md: Path) -> str:
    """The first markdown table of a report (one row per algorithm and scenario)."""
    lines, out = report_md.read_text().splitlines(), []
    for line in lines:
        if line.startswith("|"):
            out.append(line)
        elif out:
            break
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", choices=EXPERIMENTS, default=list(EXPERIMENTS),
                        help="experiments to run (default: all, in RESULTS.md's order)")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--jobs", type=int, default=2, help="runs at once (joblib launcher), 1 torch thread each")
    parser.add_argument("--out", default=str(ROOT / "outputs" / "reproduce"),
                        help="one sweep dir per experiment under it")
    parser.add_argument("--force", action="store_true", help="rerun experiments that already have a report")
    parser.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides passed to every run (after --)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    root = Path(args.out)
    status = 0
    for name in args.only:
        out = root / name
        cmd = train_command(name, args.seeds, out, args.jobs, args.overrides)
        print(f"## {name}\n\n```\n{' '.join(cmd)}\n```\n", flush=True)
        if args.dry_run:
            continue
        report_md = out / "report" / "report.md"
        if report_md.is_file() and not args.force:
            print(f"(already reported in {report_md}; --force reruns it)\n")
        else:
            out.mkdir(parents=True, exist_ok=True)
            with (out / "train.log").open("w") as log:
                proc = subprocess.run(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                                      env=dict(os.environ, CI="true"))
            if proc.returncode != 0:
                # The report lists the runs that failed; the other experiments still run.
                print(f"{name}: the sweep exited with {proc.returncode}, see {out / 'train.log'}\n")
                status = 1
            report_md = Path(build_report([out], out / "report")["report_md"])
        print(report_table(report_md) + f"\n\nreport: {report_md}\n", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
