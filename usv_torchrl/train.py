"""Train the improved DDPG of Hua et al. (2024) on a USV scenario.

    python -m usv_torchrl.train                                   # paper_20x20, improved_ddpg
    python -m usv_torchrl.train scenario=map_15x15_50 episodes=600
    python -m usv_torchrl.train scenario_file=my_map.yaml
    python -m usv_torchrl.train -m seed=0,1,2 algo.tau=0.005,0.009
    python -m usv_torchrl.train resume=outputs/2026-12-14/10-00-00   # continue an interrupted run

Two in-process collectors (boats from the start and from the goal) run one shared exploration
policy and feed one prioritized replay buffer; DDPGLoss with soft target updates learns from
it. The last line of stdout is the final evaluation's JSON (as ``usv_torchrl.evaluate`` prints it).
Files of a run (under its Hydra output directory): see README "Outputs of a run".
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.config import env_options, register_configs
from usv_torchrl.envs.rewards import REWARD_TERMS
from usv_torchrl.evaluation.convergence import convergence_report
from usv_torchrl.evaluation.greedy import greedy_evaluation
from usv_torchrl.training.checkpoint import (
    load_checkpoint, rng_state, save_checkpoint, seed_everything, set_rng_state,
)
from usv_torchrl.training.episodes import EpisodeTracker
from usv_torchrl.training.factories import (
    CONF_DIR, load_map_pool, load_scenario, make_collectors, make_environment, make_logger,
)
from usv_torchrl.training.map_pool import curriculum_limit

EPISODE_FIELDS = (
    ["episode", "phase", "direction", "return", "steps", "success", "collision"]
    + [f"term_{k}" for k in REWARD_TERMS]
    + ["frames", "updates", "wall_time"]
)
EVAL_FIELDS = ["episode", "frames", "updates", "wall_time", "success", "mode", "path_length", "path_ratio",
               "min_clearance", "max_heading_change_deg", "success_rate", "collision_rate", "map_pool_limit"]


RESUME_OVERRIDABLE = ("episodes", "frames", "progress", "logger", "threads")


def _overridden(key: str, cfg: DictConfig, saved: DictConfig) -> bool:
    """Whether ``key=...`` was given on this job's command line (from Python: whether it differs)."""
    try:
        overrides = HydraConfig.get().overrides.task
    except ValueError:  # not under a Hydra app (train() called from Python)
        return cfg.get(key) != saved.get(key)
    return any(o.split("=", 1)[0].lstrip("+~") == key for o in overrides)


class _Stop(Exception):
    """Raised at the end of the loop iteration in which SIGTERM arrived, so that a killed run saves
    a consistent checkpoint first (raising inside the handler could stop the run mid-iteration,
    e.g. after a batch was collected but before its episodes and counters were recorded)."""


def _progress_enabled(cfg: DictConfig) -> bool:
    return bool(cfg.progress) and os.environ.get("CI", "").lower() not in ("1", "true")


def _append_csv(path: Path, fields: list[str], rows: list[dict]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerows(rows)


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


class SuiteEvaluation:
    """A periodic evaluation of a generated-map run: the policy on the held-out maps (forward only)."""

    def __init__(self, maps, suite, success_target: float) -> None:
        self.maps, self.suite = maps, suite
        agg = suite.aggregate
        # "success" (what the convergence report reads) is the suite reaching the target rate.
        self.metrics = dict(agg, success=bool(agg["success_rate"] >= success_target), mode="suite",
                            path_ratio=agg.get("median_path_ratio"))


def _returns_figure(fig_dir: Path, episode_rows: list[dict], window: int) -> dict[str, str]:
    """The return curve of the train-phase episodes (Fig. 12), if there are any."""
    import numpy as np

    from usv_torchrl.plotting import plot_return_curve

    train_rows = [r for r in episode_rows if r["phase"] == "train"]
    if not train_rows:
        return {}
    ep = np.array([int(r["episode"]) for r in train_rows])
    ret = np.array([float(r["return"]) for r in train_rows])
    return {"returns": str(plot_return_curve(ep, ret, fig_dir / "returns.png", window=window))}


def write_suite_figures(run_dir: Path, evaluation: SuiteEvaluation, episode_rows: list[dict]) -> dict[str, str]:
    """A generated-map run's figures: the contact sheet of the held-out maps and the return curve."""
    from usv_torchrl.plotting.contact_sheet import plot_contact_sheet

    fig_dir = run_dir / "figures"
    outcomes = [m["outcome"] for m in evaluation.suite.per_map]
    out = {"contact_sheet": str(plot_contact_sheet(evaluation.maps, evaluation.suite.trajectories, outcomes,
                                                   fig_dir / "contact_sheet.png", title="held-out maps"))}
    out.update(_returns_figure(fig_dir, episode_rows, window=200))  # thousands of short episodes
    return out


def write_figures(run_dir: Path, scenario, result, episode_rows: list[dict]) -> dict[str, str]:
    """The paper's figures for this run: Fig. 9 (path), 10 (steering, distance), 11 (X, Y), 12 (returns)."""
    from usv_torchrl.plotting import plot_path_on_map, plot_steering_and_distance, plot_xy_per_step

    fig_dir = run_dir / "figures"
    out = {}
    # The boats first, the planned path last so that it is drawn on top.
    paths = {"forward boat": result.forward, "backward boat": result.backward}
    paths[f"planned ({result.metrics['mode']})"] = result.path.points
    out["path"] = str(plot_path_on_map(scenario, paths, fig_dir / "path.png", title=scenario.name))
    out["steering"] = str(plot_steering_and_distance(result.path.points, fig_dir / "steering_distance.png"))
    out["xy"] = str(plot_xy_per_step(result.path.points, fig_dir / "xy_per_step.png"))
    out.update(_returns_figure(fig_dir, episode_rows, window=50))
    return out


def train(cfg: DictConfig) -> dict[str, Any]:
    """Run one training job; returns the final evaluation metrics (plus ``convergence``)."""
    # ---------------------------------------------------------------- setup
    resume_state = load_checkpoint(cfg.resume) if cfg.resume else None
    if resume_state is not None:
        # Continue in the original run directory with the original config (the curve continues).
        # Run-length and display settings given on the command line still apply.
        run_dir = Path(resume_state["run_dir"])
        saved = OmegaConf.create(resume_state["config"])
        for key in RESUME_OVERRIDABLE:
            if _overridden(key, cfg, saved):
                saved[key] = cfg[key]
        saved.resume = cfg.resume
        cfg = saved
    else:
        run_dir = Path(cfg.run_dir) if cfg.run_dir else Path(HydraConfig.get().runtime.output_dir)
        # Checked before anything is written: a refused run must not overwrite the old run's config.yaml.
        if (run_dir / "episodes.csv").exists() or (run_dir / "evals.csv").exists():
            raise FileExistsError(f"{run_dir} already holds a run; pass resume={run_dir} to continue it")
    run_dir.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    seed_everything(int(cfg.seed))
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))

    generated = load_map_pool(cfg)  # None: one fixed map
    if generated is None:
        scenario, train_maps, held_out, env_extra = load_scenario(cfg), None, None, {}
    else:
        train_maps, held_out, _ = generated
        scenario = held_out[0]  # what a checkpoint names as its scenario (evaluate's default map)
        env_extra = {"map_sampling": "per_reset"}
    directions = ["forward", "backward"][: int(cfg.algo.collectors)]
    envs = [make_environment(cfg, train_maps or scenario, direction=d, **env_extra) for d in directions]
    for i, env in enumerate(envs):
        env.set_seed(int(cfg.seed) * 1000 + i)
    algorithm = make_algorithm(cfg, envs)  # networks, exploration policy, buffer, losses, optimizers
    policies = [algorithm.collector_policy(i) for i in range(len(envs))]
    collectors = make_collectors(cfg, policies, scenario, envs=envs)
    logger = make_logger(cfg, run_dir)
    trackers = [EpisodeTracker(env.batch_size[0], cfg.device) for env in envs]
    eval_options = env_options(cfg.env) | {"shaping_gamma": float(cfg.algo.gamma)}

    counters = {"frames": 0, "updates": 0, "episodes": 0, "train_episodes": 0, "warmup_episodes": 0,
                "batches": 0, "wall_time": 0.0, "update_debt": 0.0, "next_eval": int(cfg.eval.interval_episodes),
                "next_checkpoint": int(cfg.checkpoint.interval_episodes)}
    episodes_csv, evals_csv = run_dir / "episodes.csv", run_dir / "evals.csv"
    if resume_state is not None:
        algorithm.load_state_dict(resume_state["algorithm"])
        counters.update(resume_state["counters"])
        for env, coll, tracker, st in zip(envs, collectors, trackers, resume_state["collectors"]):
            coll.load_state_dict(st["collector"], strict=False)
            env.set_sim_state(st["env"])
            coll._carrier = st["carrier"]  # the in-flight observation (not in Collector.state_dict)
            tracker.load_state_dict(st["tracker"])
        set_rng_state(resume_state["rng"])
        # Rows written after the checkpoint belong to the lost segment: cut them so the curve continues.
        for path, key in ((episodes_csv, "episodes"), (evals_csv, None)):
            rows = _read_csv(path)
            keep = [r for r in rows if (int(r["episode"]) < counters["episodes"] if key else int(r["frames"]) <= counters["frames"])]
            if path.exists():
                path.unlink()
            if keep:
                _append_csv(path, EPISODE_FIELDS if key else EVAL_FIELDS, keep)

    def checkpoint(tag: str = "last") -> Path:
        state = {
            "run_dir": str(run_dir),
            "config": OmegaConf.to_container(cfg, resolve=True),
            "observation_dim": envs[0].observation_dim,
            "env_options": eval_options,
            "scenario": scenario.to_dict(),
            "algorithm": algorithm.state_dict(with_buffer=bool(cfg.checkpoint.save_buffer)),
            "counters": dict(counters),
            "rng": rng_state(),
            "collectors": [
                {"collector": c.state_dict(), "env": e.get_sim_state(), "carrier": c._carrier.clone(),
                 "tracker": t.state_dict()}
                for c, e, t in zip(collectors, envs, trackers)
            ],
        }
        return save_checkpoint(run_dir / "checkpoints" / f"{tag}.pt", state)

    def evaluate_now(record: bool = True):
        if held_out is None:
            result = greedy_evaluation(algorithm.actor, scenario, eval_options, cfg.eval.meet_radius,
                                       cfg.eval.max_steps, cfg.device)
        else:
            from usv_torchrl.evaluation.suite import suite_evaluation

            suite = suite_evaluation(algorithm.actor, held_out, eval_options, cfg.eval.max_steps, cfg.device)
            result = SuiteEvaluation(held_out, suite, float(cfg.eval.suite_success_target))
        row = dict(result.metrics, episode=counters["train_episodes"], frames=counters["frames"],
                   updates=counters["updates"], wall_time=round(counters["wall_time"], 3),
                   map_pool_limit=envs[0].map_pool_limit if held_out is not None else None)
        if not record:  # the policy was already evaluated at this point: no duplicate row
            return result
        _append_csv(evals_csv, EVAL_FIELDS, [row])
        if logger is not None:
            for k in ("success", "path_length", "path_ratio", "min_clearance", "max_heading_change_deg",
                      "success_rate", "collision_rate"):
                if isinstance(row.get(k), (int, float)) and row[k] is not None:
                    logger.log_scalar(f"eval/{k}", float(row[k]), step=counters["frames"])
        return result

    if resume_state is None:
        pretrain_metrics = algorithm.pretrain()  # e.g. demonstrations (algo.imitation)
        if pretrain_metrics and logger is not None:
            for k, v in pretrain_metrics.items():
                logger.log_scalar(f"pretrain/{k}", v, step=0)

    # ---------------------------------------------------------------- training loop
    progress = None
    if _progress_enabled(cfg):
        from tqdm import tqdm

        progress = tqdm(total=int(cfg.episodes), initial=min(counters["train_episodes"], int(cfg.episodes)),
                        desc="episodes", unit="ep", dynamic_ncols=True)
    recent: list[dict] = []
    frames_per_batch = sum(int(cfg.env.num_envs) * int(cfg.env.steps_per_batch) for _ in envs)
    frame_budget = int(cfg.frames) if cfg.frames else math.inf
    stop_requested: list[int] = []
    previous_handler = signal.signal(signal.SIGTERM, lambda signum, _frame: stop_requested.append(signum))
    iterators = [iter(c) for c in collectors]
    t_start = time.perf_counter() - counters["wall_time"]
    try:
        while counters["train_episodes"] < int(cfg.episodes) and counters["frames"] < frame_budget:
            learning = counters["frames"] >= int(cfg.algo.warmup_frames)
            rows = []
            batches = [next(it) for it in iterators]  # [num_envs, steps_per_batch] each
            algorithm.store(batches)
            for batch, tracker in zip(batches, trackers):
                rows += tracker.update(batch)
            counters["frames"] += frames_per_batch
            counters["batches"] += 1
            algorithm.exploration_step(int(cfg.env.steps_per_batch))
            if train_maps is not None and float(cfg.curriculum.start_fraction) < 1.0:
                run_progress = max(counters["train_episodes"] / max(int(cfg.episodes), 1),
                                   counters["frames"] / frame_budget)
                limit = curriculum_limit(len(train_maps), run_progress, float(cfg.curriculum.start_fraction),
                                         float(cfg.curriculum.ramp))
                for env in envs:
                    env.set_map_pool_limit(limit)

            metrics: dict[str, float] = {}
            if learning and algorithm.ready():
                counters["update_debt"] += float(cfg.algo.updates_per_frame) * frames_per_batch
                progress_frac = counters["train_episodes"] / max(int(cfg.episodes), 1)
                while counters["update_debt"] >= 1.0:
                    metrics = algorithm.update(progress_frac)
                    counters["updates"] += 1
                    counters["update_debt"] -= 1.0
            counters["wall_time"] = time.perf_counter() - t_start

            for r in rows:
                phase = "train" if learning else "warmup"
                r.update(episode=counters["episodes"], phase=phase, frames=counters["frames"],
                         updates=counters["updates"], wall_time=round(counters["wall_time"], 3))
                counters["episodes"] += 1
                counters["train_episodes" if learning else "warmup_episodes"] += 1
            if rows:
                _append_csv(episodes_csv, EPISODE_FIELDS, rows)
                recent = (recent + rows)[-100:]
            if logger is not None and (rows or metrics):
                step = counters["frames"]
                for r in rows:
                    logger.log_scalar("train/episode_return", r["return"], step=step)
                for k, v in metrics.items():
                    logger.log_scalar(f"train/{k}", v, step=step)
                logger.log_scalar("train/exploration", algorithm.exploration_scale(), step=step)

            if counters["train_episodes"] >= counters["next_eval"]:
                evaluate_now()
                counters["next_eval"] += int(cfg.eval.interval_episodes)
            if counters["train_episodes"] >= counters["next_checkpoint"]:
                checkpoint()
                counters["next_checkpoint"] += int(cfg.checkpoint.interval_episodes)
            if progress is not None:
                progress.n = min(counters["train_episodes"], int(cfg.episodes))
                if recent:
                    progress.set_postfix(
                        fps=f"{counters['frames'] / max(counters['wall_time'], 1e-9):.0f}",
                        ret=f"{sum(r['return'] for r in recent) / len(recent):.1f}",
                        succ=f"{sum(r['success'] for r in recent) / len(recent):.2f}",
                        upd=counters["updates"],
                    )
                progress.refresh()
            if stop_requested:
                raise _Stop()
    except (KeyboardInterrupt, _Stop):
        counters["wall_time"] = time.perf_counter() - t_start
        path = checkpoint()
        for c in collectors:
            c.shutdown()
        print(f"interrupted: checkpoint written to {path}; continue with resume={run_dir}", file=sys.stderr)
        raise SystemExit(130)
    finally:
        signal.signal(signal.SIGTERM, previous_handler)
        if progress is not None:
            progress.close()

    # ---------------------------------------------------------------- final evaluation
    last = _read_csv(evals_csv)
    result = evaluate_now(record=not last or int(last[-1]["frames"]) != counters["frames"])
    checkpoint()
    for c in collectors:
        c.shutdown()
    episode_rows = _read_csv(episodes_csv)
    eval_rows = _read_csv(evals_csv)
    convergence = convergence_report(episode_rows, eval_rows)
    final = dict(result.metrics)
    final.update(
        algo=cfg.algo.name, seed=int(cfg.seed), episodes=counters["train_episodes"],
        warmup_episodes=counters["warmup_episodes"], frames=counters["frames"], updates=counters["updates"],
        wall_time=round(counters["wall_time"], 2),
    )
    final["convergence"] = convergence
    if held_out is None:
        final["figures"] = write_figures(run_dir, scenario, result, episode_rows)
    else:
        final["figures"] = write_suite_figures(run_dir, result, episode_rows)
        final["per_map"] = result.suite.per_map
    (run_dir / "eval.json").write_text(json.dumps(final, indent=2))
    if logger is not None:
        logger.log_hparams(OmegaConf.to_container(cfg, resolve=True))
    return final


register_configs()


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_main(cfg: DictConfig) -> float:
    final = train(cfg)
    print(json.dumps(final))
    # The return value is what Hydra sweepers optimise: lower is better.
    return float(final["path_ratio"]) if final.get("path_ratio") else float("inf")


def main() -> None:
    _hydra_main()


if __name__ == "__main__":
    main()
