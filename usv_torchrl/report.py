"""Summarize multirun directories: one table row per (algorithm, scenario), mean +- std over seeds.

    python -m usv_torchrl.report multirun/table4/2026-01-01_10-00-00 [MORE DIRS...] [-o OUT]
    usv-report multirun/ablations/... -o reports/ablations

Walks every DIR for run directories (a directory holding ``config.yaml`` and ``episodes.csv``,
as ``usv_torchrl.train`` writes them), groups them by (``algo.label`` or ``algo.name``, scenario
name) and writes into OUT (default: the first DIR):

* ``report.csv`` and ``report.md``: per group the number of seeds and mean +- std over seeds of
  the final greedy evaluation (``eval.json``): success rate, path length, path / shortest path,
  jitter (max and mean heading change), convergence episode in both senses
  (``convergence.convergence_episode``: the return curve settles; ``convergence.solved_episode``:
  every periodic greedy evaluation succeeds from then on) and wall-clock time;
* a "Missing or failed runs" section in ``report.md`` (and ``missing_runs.csv``): every run
  directory without a readable ``eval.json`` (crashed, killed, still running), and every
  Hydra job directory (``.hydra/``) that never wrote ``episodes.csv``. Such runs are never
  averaged in and never silently dropped;
* ``figures/paths_<scenario>.png``: the final planned path of every algorithm (seed 0, else its
  lowest seed) on the map. ``eval.json`` does not store the path's points, so the run's
  ``checkpoints/last.pt`` is re-evaluated with the same greedy evaluation (deterministic); a
  run without a checkpoint is left out of the figure and ``report.md`` says so;
* ``figures/returns_<scenario>.png``: the training return curves (moving average, mean +- one
  std band over seeds) per algorithm.

Statistics: the mean over the seeds that have the value, and the sample standard deviation
(``ddof=1``; empty for a single value). A metric that is ``null`` for some seeds (``path_length``
of a failed plan, a run that never converged) is averaged over the others, and the table shows
how many seeds it is over (``_n`` columns in the CSV, ``(k/n)`` in the markdown).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from usv_torchrl.cli import exit_on_user_error
from usv_torchrl.errors import UserError
from usv_torchrl.scenario import Scenario
from usv_torchrl.training.run_log import EPISODES_FILE, read_rows, write_rows

#: (column key, markdown header, getter path in eval.json, digits)
METRICS: tuple[tuple[str, str, tuple[str, ...], int], ...] = (
    ("success_rate", "success rate", ("success",), 2),
    ("forward_success_rate", "forward boat alone", ("forward_success",), 2),
    ("path_length", "path length (m)", ("path_length",), 2),
    ("path_ratio", "path / shortest", ("path_ratio",), 3),
    ("forward_path_ratio", "forward alone path / shortest", ("forward_path_ratio",), 3),
    ("max_heading_change_deg", "max heading change (deg)", ("max_heading_change_deg",), 1),
    ("mean_heading_change_deg", "mean heading change (deg)", ("mean_heading_change_deg",), 2),
    ("convergence_episode", "convergence episode", ("convergence", "convergence_episode"), 0),
    ("solved_episode", "solved episode", ("convergence", "solved_episode"), 0),
    ("forward_solved_episode", "forward alone solved episode", ("convergence", "forward_solved_episode"), 0),
    ("last100_success_forward", "last-100 success, forward", ("convergence", "last100_success_forward"), 2),
    ("last100_success_backward", "last-100 success, backward", ("convergence", "last100_success_backward"), 2),
    ("worst100_success_forward", "worst 100 after solved, forward", ("convergence", "worst100_success_forward"), 2),
    ("worst100_success_backward", "worst 100 after solved, backward", ("convergence", "worst100_success_backward"), 2),
    ("wall_time", "wall-clock (s)", ("wall_time",), 1),
)
CSV_FIELDS = ["algo", "scenario", "seeds", "seed_list", "failed"] + [
    f"{k}_{s}" for k, *_ in METRICS for s in ("mean", "std", "n", "ci_low", "ci_high", "values")
]
#: resamples of the percentile bootstrap of the mean over seeds (seeded: the same report twice)
BOOTSTRAP_RESAMPLES = 10_000


@dataclass
class Run:
    path: Path
    config: dict | None
    eval: dict | None
    problem: str | None = None  # why this run has no usable eval.json
    algo: str = "?"
    scenario: str = "?"
    seed: int | None = None

    @property
    def ok(self) -> bool:
        return self.eval is not None


@dataclass
class Group:
    algo: str
    scenario: str
    runs: list[Run] = field(default_factory=list)


# ----------------------------------------------------------------------------------------------
# discovery
# ----------------------------------------------------------------------------------------------


def find_run_dirs(root: Path) -> tuple[list[Path], list[Path]]:
    """``(run dirs, incomplete dirs)`` under ``root`` (``root`` itself included).

    A run dir holds ``config.yaml`` and ``episodes.csv``. An incomplete dir is a Hydra job
    directory (it has ``.hydra/``) or a directory with ``config.yaml`` but no ``episodes.csv``:
    a job that failed before its first episode.
    """
    runs, incomplete = [], []
    root = Path(root)
    candidates = [root, *sorted(p for p in root.rglob("*") if p.is_dir())]
    for d in candidates:
        if ".hydra" in d.relative_to(root).parts or d.name == ".hydra":
            continue
        has_cfg, has_ep = (d / "config.yaml").is_file(), (d / EPISODES_FILE).is_file()
        if has_cfg and has_ep:
            runs.append(d)
        elif has_cfg or (d / ".hydra").is_dir():
            incomplete.append(d)
    return runs, incomplete


def _load_yaml(path: Path) -> dict | None:
    from omegaconf import OmegaConf

    try:
        data = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    except Exception:
        return None
    return data if isinstance(data, dict) else None


def _hydra_config(d: Path) -> dict | None:
    """The job's config from ``.hydra/config.yaml`` (for runs that died before writing theirs)."""
    p = d / ".hydra" / "config.yaml"
    return _load_yaml(p) if p.is_file() else None


def scenario_name(cfg: dict) -> str:
    if cfg.get("scenario_file"):
        path = Path(str(cfg["scenario_file"]))
        data = _load_yaml(path) if path.is_file() else None
        return str((data or {}).get("name") or path.stem)
    sc = cfg.get("scenario")
    return str(sc.get("name") or "scenario") if isinstance(sc, dict) else "?"


def algo_name(cfg: dict) -> str:
    algo = cfg.get("algo") or {}
    return str(algo.get("label") or algo.get("name") or "?")


def load_run(d: Path, complete: bool = True) -> Run:
    cfg = _load_yaml(d / "config.yaml") if (d / "config.yaml").is_file() else None
    if cfg is None:
        cfg = _hydra_config(d)
    run = Run(d, cfg, None)
    if cfg is not None:
        run.algo, run.scenario = algo_name(cfg), scenario_name(cfg)
        try:
            run.seed = int(cfg.get("seed"))
        except (TypeError, ValueError):
            run.seed = None
    if not complete:
        run.problem = "no episodes.csv (the job failed before its first episode)"
        return run
    if cfg is None:
        run.problem = "config.yaml unreadable"
        return run
    ev = d / "eval.json"
    if not ev.is_file():
        run.problem = "no eval.json (crashed, killed or still running)"
        return run
    try:
        data = json.loads(ev.read_text())
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
    except (ValueError, OSError) as exc:
        run.problem = f"eval.json unparsable ({exc})"
        return run
    run.eval = data
    return run


def collect_runs(dirs: Sequence[Path]) -> list[Run]:
    runs, seen = [], set()
    for root in dirs:
        found, incomplete = find_run_dirs(Path(root))
        for d, complete in [(d, True) for d in found] + [(d, False) for d in incomplete]:
            key = d.resolve()
            if key in seen:
                continue
            seen.add(key)
            runs.append(load_run(d, complete))
    return runs


# ----------------------------------------------------------------------------------------------
# statistics
# ----------------------------------------------------------------------------------------------


def _get(d: dict, keys: tuple[str, ...]):
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    if isinstance(d, bool):
        return float(d)
    if isinstance(d, (int, float)) and math.isfinite(float(d)):
        return float(d)
    return None


def mean_std(values: Sequence[float | None]) -> tuple[float | None, float | None, int]:
    """Mean and sample std (ddof=1) of the non-null values, and their count."""
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if v.size == 0:
        return None, None, 0
    std = float(v.std(ddof=1)) if v.size > 1 else None
    return float(v.mean()), std, int(v.size)


def bootstrap_ci(values: Sequence[float | None], level: float = 0.95) -> tuple[float | None, float | None]:
    """Percentile bootstrap confidence interval of the mean over the non-null values (``None``
    with fewer than two): resample the seeds with replacement, take the mean, read the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles. Seeded, so a report is reproducible."""
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if v.size < 2:
        return None, None
    rng = np.random.default_rng(0)
    means = v[rng.integers(0, v.size, size=(BOOTSTRAP_RESAMPLES, v.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def group_runs(runs: Sequence[Run]) -> list[Group]:
    groups: dict[tuple[str, str], Group] = {}
    for r in runs:
        groups.setdefault((r.algo, r.scenario), Group(r.algo, r.scenario)).runs.append(r)
    return list(groups.values())


def summarize(group: Group) -> dict[str, Any]:
    ok = sorted((r for r in group.runs if r.ok), key=lambda r: (r.seed is None, r.seed or 0))
    row: dict[str, Any] = {
        "algo": group.algo, "scenario": group.scenario, "seeds": len(ok),
        "seed_list": " ".join(str(r.seed) for r in ok), "failed": len(group.runs) - len(ok),
    }
    for key, _, path, _ in METRICS:
        values = [_get(r.eval, path) for r in ok]
        m, s, n = mean_std(values)
        row[f"{key}_mean"], row[f"{key}_std"], row[f"{key}_n"] = m, s, n
        row[f"{key}_ci_low"], row[f"{key}_ci_high"] = bootstrap_ci(values)
        row[f"{key}_values"] = " ".join("-" if v is None else f"{float(v):g}" for v in values)  # seed order
    return row


def _fmt(row: dict, key: str, digits: int) -> str:
    m, s, n, total = row[f"{key}_mean"], row[f"{key}_std"], row[f"{key}_n"], row["seeds"]
    if m is None:
        return "-"
    text = f"{m:.{digits}f}" + (f" ± {s:.{digits}f}" if s is not None else "")
    return text + (f" ({n}/{total})" if n < total else "")


# ----------------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------------


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"


def _train_returns(run: Run) -> np.ndarray:
    rows = read_rows(run.path / EPISODES_FILE)
    out = []
    for r in rows:
        if str(r.get("phase", "train")).lower() != "train":
            continue
        try:
            out.append(float(r["return"]))
        except (KeyError, TypeError, ValueError):
            continue
    return np.asarray(out, dtype=np.float64)


def replan(run: Run):
    """``(scenario, points, metrics)`` of the run's final policy, re-evaluated from its checkpoint.

    ``None`` (and the reason) when the run has no checkpoint.
    """
    ckpt = run.path / "checkpoints" / "last.pt"
    if not ckpt.is_file():
        return None, f"no checkpoint ({ckpt.relative_to(run.path)})"
    import torch

    from usv_torchrl.evaluate import load_actor  # lazy: torch, only the path figures roll an actor out
    from usv_torchrl.evaluation.greedy import greedy_evaluation  # lazy: torch, as above

    with torch.no_grad():
        actor, state = load_actor(ckpt)
        scenario = Scenario.from_dict(state["scenario"], source=f"{ckpt} (training scenario)")
        radius = state["config"]["eval"]["meet_radius"]
        max_steps = state["config"]["eval"].get("max_steps")
        result = greedy_evaluation(actor, scenario, dict(state["env_options"]), radius, max_steps)
    return (scenario, result.path.points, result.metrics), None


def write_figures(groups: Sequence[Group], fig_dir: Path, notes: list[str]) -> dict[str, str]:
    from usv_torchrl.plotting import plot_path_on_map, plot_return_curves  # lazy: matplotlib

    figures: dict[str, str] = {}
    scenarios: dict[str, list[Group]] = {}
    for g in groups:
        if any(r.ok for r in g.runs):
            scenarios.setdefault(g.scenario, []).append(g)
    for name, gs in scenarios.items():
        slug = _slug(name)
        # returns with seed bands
        curves = {}
        for g in gs:
            runs = [_train_returns(r) for r in g.runs if r.ok]
            runs = [r for r in runs if r.size]
            if runs:
                curves[g.algo] = runs
        if curves:
            figures[f"returns {name}"] = str(plot_return_curves(
                curves, fig_dir / f"returns_{slug}.png", title=f"{name}: training return (mean ± std over seeds)"))
        else:
            notes.append(f"returns_{slug}.png not written: no train-phase episode in any run of {name}")
        # final planned paths
        paths, scenario = {}, None
        for g in gs:
            ok = sorted((r for r in g.runs if r.ok), key=lambda r: (r.seed is None, r.seed or 0))
            run = ok[0]
            try:
                planned, why = replan(run)
            except Exception as exc:  # an unreadable / incompatible checkpoint
                planned, why = None, f"re-evaluation failed ({type(exc).__name__}: {exc})"
            if planned is None:
                notes.append(f"path of {g.algo} on {name} (seed {run.seed}, {run.path}) not drawn: {why}")
                continue
            sc, points, metrics = planned
            scenario = scenario or sc
            paths[f"{g.algo} (seed {run.seed}, {metrics['mode']})"] = points
            want, got = _get(run.eval, ("path_length",)), metrics.get("path_length")
            same = (want is None and got is None) or (
                want is not None and got is not None and abs(want - got) <= 1e-3 * max(1.0, abs(want)))
            if not same:
                notes.append(f"path of {g.algo} on {name} (seed {run.seed}): the re-evaluated path length "
                             f"{got} differs from eval.json's {want}")
        if paths:
            figures[f"paths {name}"] = str(plot_path_on_map(
                scenario, paths, fig_dir / f"paths_{slug}.png", title=f"{name}: final planned paths"))
        else:
            notes.append(f"paths_{slug}.png not written: no run of {name} has a checkpoint to re-evaluate")
    return figures


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------


def _write_markdown(path: Path, dirs, rows, missing: list[Run], figures, notes, out_dir: Path) -> None:
    lines = ["# Experiment report", "", "Sources: " + ", ".join(f"`{d}`" for d in dirs), ""]
    lines += ["Mean ± sample std over seeds of the final greedy evaluation (`eval.json`); `(k/n)`: the "
              "metric exists for k of the n seeds (a failed plan has no path length, a run that never "
              "converged no convergence episode). Convergence episode: the return curve settles "
              "(`convergence.convergence_episode`); solved episode: every greedy evaluation succeeds "
              "from then on (`convergence.solved_episode`). Definitions: `docs/metrics.md`.", ""]
    head = ["algorithm", "scenario", "seeds"] + [h for _, h, _, _ in METRICS]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        failed = f" (+{row['failed']} failed)" if row["failed"] else ""
        cells = [row["algo"], row["scenario"], str(row["seeds"]) + failed]
        cells += [_fmt(row, k, d) for k, _, _, d in METRICS]
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("| (no runs found) |" + " |" * (len(head) - 1))
    lines += ["", "## Per seed, with 95% bootstrap intervals", "",
              "Each metric's value per seed (seed order of `seeds`; `-`: none) and the 95% percentile "
              "bootstrap interval of the mean over seeds (`report.csv`: `<metric>_ci_low`, `_ci_high`, "
              "`_values`).", ""]
    for row in rows:
        lines.append(f"- **{row['algo']}** on {row['scenario']} (seeds {row['seed_list'] or '-'}):")
        for key, header, _, digits in METRICS:
            lo, hi = row[f"{key}_ci_low"], row[f"{key}_ci_high"]
            ci = f" [{lo:.{digits}f}, {hi:.{digits}f}]" if lo is not None else ""
            lines.append(f"  - {header}: {row[f'{key}_values'] or '-'}{ci}")
    lines += ["", "## Missing or failed runs", ""]
    if missing:
        lines += ["| run directory | algorithm | scenario | seed | problem |", "|---|---|---|---|---|"]
        for r in missing:
            seed = r.seed if r.seed is not None else "?"
            lines.append(f"| `{r.path}` | {r.algo} | {r.scenario} | {seed} | {r.problem} |")
    else:
        lines.append("None: every run directory has a readable `eval.json`.")
    lines += ["", "## Figures", ""]
    for label, p in figures.items():
        rel = Path(p).relative_to(out_dir) if Path(p).is_relative_to(out_dir) else Path(p)
        lines.append(f"- {label}: `{rel}`")
    if not figures:
        lines.append("- none")
    if notes:
        lines += ["", "Notes:", ""] + [f"- {n}" for n in notes]
    path.write_text("\n".join(lines) + "\n")


def build_report(dirs: list[Path], out_dir: Path) -> dict:
    """Write ``report.md``, ``report.csv``, ``missing_runs.csv`` and ``figures/`` into ``out_dir``.

    Returns ``{"rows": [...], "missing": [{"path", "algo", "scenario", "seed", "problem"}],
    "figures": {label: path}, "notes": [...], "report_md", "report_csv"}``.
    """
    dirs = [Path(d) for d in dirs]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = collect_runs(dirs)
    groups = group_runs(runs)
    rows = [summarize(g) for g in groups if any(r.ok for r in g.runs)]
    missing = sorted((r for r in runs if not r.ok), key=lambda r: str(r.path))
    notes: list[str] = []
    figures = write_figures(groups, out_dir / "figures", notes)

    csv_path = out_dir / "report.csv"
    write_rows(csv_path, CSV_FIELDS, rows)  # None is written as an empty cell
    missing_rows = [{"path": str(r.path), "algo": r.algo, "scenario": r.scenario, "seed": r.seed,
                     "problem": r.problem} for r in missing]
    write_rows(out_dir / "missing_runs.csv", ["path", "algo", "scenario", "seed", "problem"], missing_rows)
    md_path = out_dir / "report.md"
    _write_markdown(md_path, dirs, rows, missing, figures, notes, out_dir)
    return {"rows": rows, "missing": missing_rows, "figures": figures, "notes": notes,
            "report_md": str(md_path), "report_csv": str(csv_path)}


#: How the entry point names itself (argparse and its one-line errors).
PROG = "usv-report"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="+", type=Path, help="multirun (or run) directories to walk")
    parser.add_argument("-o", "--out", type=Path, default=None, help="output directory (default: the first DIR)")
    parser.add_argument("--trust-checkpoint", action="store_true",
                        help="re-plan from checkpoints the safe loader refuses (older releases' runs); "
                             "their pickle can run any code, so only for runs you trust")
    args = parser.parse_args(argv)
    trust = contextlib.nullcontext()
    if args.trust_checkpoint:
        from usv_torchrl.training.checkpoint import trusting_checkpoints  # lazy: torch, for re-planning only

        trust = trusting_checkpoints(True)
    with exit_on_user_error(PROG), trust:
        for d in args.dirs:
            if not d.is_dir():
                raise UserError(f"{d}: {'not a directory' if d.exists() else 'no such directory'}")
        out = args.out or args.dirs[0]
        try:
            result = build_report(args.dirs, out)
        except OSError as err:
            if err.filename is None:  # not about a file of the user's: a bug, keep its traceback
                raise
            raise UserError(f"{err.filename}: {err.strerror or err}") from err
    n_ok = sum(r["seeds"] for r in result["rows"])
    print(f"{len(result['rows'])} groups, {n_ok} runs, {len(result['missing'])} missing or failed; "
          f"wrote {result['report_md']} and {result['report_csv']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
