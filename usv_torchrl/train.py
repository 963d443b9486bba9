"""Train the improved DDPG of Hua et al. (2024) on a USV scenario.

    python -m usv_torchrl.train                                   # paper_20x20, improved_ddpg
    python -m usv_torchrl.train scenario=map_15x15_50 episodes=600
    python -m usv_torchrl.train scenario_file=my_map.yaml
    python -m usv_torchrl.train -m seed=0,1,2 algo.tau=0.005,0.009
    python -m usv_torchrl.train resume=outputs/2026-12-14/10-00-00   # continue an interrupted run

Two in-process collectors (boats from the start and from the goal) run the one shared actor, each
with its own exploration noise (halved while its greedy boat arrives), and feed one prioritized
replay buffer; DDPGLoss with soft target updates learns from it, and the greedy evaluations sail
its target (Polyak-averaged) actor. The last line of stdout is the final evaluation's JSON (as
``usv_torchrl.evaluate`` prints it).
Files of a run (under its Hydra output directory): see README "Outputs of a run".
"""

from __future__ import annotations

import json
from typing import Any

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.cli import exit_on_user_error, run_hydra
from usv_torchrl.config import env_options, register_configs
from usv_torchrl.evaluation.convergence import convergence_report
from usv_torchrl.evaluation.periodic import PeriodicEvaluation
from usv_torchrl.training.checkpoint import seed_everything
from usv_torchrl.training.episodes import EpisodeTracker
from usv_torchrl.training.factories import CONF_DIR, make_collectors, make_logger
from usv_torchrl.training.progress import log_scalars, log_training, progress_bar, record_evaluation
from usv_torchrl.training.run import (
    RunParts,
    checkpoint_on_stop,
    make_environments,
    make_maps,
    open_run,
    pool_limit,
)
from usv_torchrl.training.schedule import Counters, Schedule


def train(cfg: DictConfig) -> dict[str, Any]:
    """Run one training job; returns the final evaluation metrics (plus ``convergence``)."""
    # Open the run: a new run directory, or the interrupted run's own directory and config
    run = open_run(cfg)
    cfg = run.cfg
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    seed_everything(int(cfg.seed))

    # Build: maps, one env per search direction, the algorithm, its collectors, the evaluation
    maps = make_maps(cfg)
    envs = make_environments(cfg, maps)
    algorithm = make_algorithm(cfg, envs)  # networks, exploration policy, buffer, losses, optimizers
    collectors = make_collectors(cfg, [algorithm.collector_policy(i) for i in range(len(envs))], maps.scenario,
                                 envs=envs)
    logger = make_logger(cfg, run.dir)
    evaluation = PeriodicEvaluation(cfg, maps.scenario, maps.held_out, env_options(cfg.env))
    counters = Counters()
    schedule = Schedule.from_config(cfg, pool_size=None if maps.pool is None else len(maps.pool))
    parts = RunParts(run, maps, envs, algorithm, collectors,
                     [EpisodeTracker(env.batch_size[0], cfg.device) for env in envs], counters, schedule,
                     evaluation.env_options)
    if run.resumed_from is not None:
        parts.restore(run.resumed_from)
    counters.start_clock()  # the demonstrations' minutes count as the run's
    if run.resumed_from is None:
        log_scalars(logger, "pretrain", algorithm.pretrain(), step=0)  # e.g. demonstrations

    # Main loop: collect, store, the updates that are due, log, evaluate and checkpoint when due
    iterators = [iter(c) for c in collectors]
    frames_per_batch = len(envs) * int(cfg.env.num_envs) * int(cfg.env.steps_per_batch)
    with progress_bar(cfg, counters) as bar, checkpoint_on_stop(parts) as stop:
        while schedule.running(counters):
            learning = schedule.learning(counters)
            batches = [next(it) for it in iterators]  # [num_envs, steps_per_batch] each
            algorithm.store(batches)
            rows = parts.finished_episodes(batches)
            counters.frames += frames_per_batch
            counters.batches += 1
            algorithm.exploration_step(int(cfg.env.steps_per_batch))
            parts.widen_curriculum()

            metrics: dict[str, float] = {}
            if learning and algorithm.ready():
                for _ in schedule.due_updates(frames_per_batch):
                    metrics = algorithm.update(schedule.progress(counters))
                    counters.updates += 1
            counters.tick()

            counters.record_episodes(rows, learning)
            run.log.add_episodes(rows)
            log_training(logger, rows, metrics, algorithm.exploration_scale(), step=counters.frames)
            if schedule.evaluation_due(counters):
                evaluated = evaluation(algorithm.evaluated_actor).metrics
                record_evaluation(run.log, logger, evaluated, counters, pool_limit(envs))
                parts.keep_if_best(evaluated)
                algorithm.adapt_to_evaluation(evaluated)  # e.g. less noise where the greedy boat arrives
            if schedule.checkpoint_due(counters):
                parts.checkpoint()
            bar.update(counters, rows)
            stop.check()

    # Final evaluation, checkpoint, convergence report and figures
    result = evaluation(algorithm.evaluated_actor)
    if not run.log.evaluated_at(counters.frames):  # a policy already evaluated gets no second row
        record_evaluation(run.log, logger, result.metrics, counters, pool_limit(envs))
        parts.keep_if_best(result.metrics)
    parts.checkpoint()
    parts.shutdown()
    episode_rows = run.log.episodes()
    final = dict(result.metrics, algo=cfg.algo.name, seed=int(cfg.seed), episodes=counters.train_episodes,
                 warmup_episodes=counters.warmup_episodes, frames=counters.frames, updates=counters.updates,
                 wall_time=round(counters.wall_time, 2))
    final["convergence"] = convergence_report(episode_rows, run.log.evaluations())
    final["best_evaluation"] = parts.best_summary()  # the metrics above are the final evaluation's
    final["figures"] = evaluation.figures(run.dir, result, episode_rows)
    if maps.held_out is not None:
        final["per_map"] = result.suite.per_map
    (run.dir / "eval.json").write_text(json.dumps(final, indent=2))
    if logger is not None:
        logger.log_hparams(OmegaConf.to_container(cfg, resolve=True))
    return final


register_configs()


#: How the entry point names itself in its one-line errors.
PROG = "usv_torchrl.train"
@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def _hydra_main(cfg: DictConfig) -> float:
    with exit_on_user_error(PROG):  # user errors end here as one line on stderr, status 1
        final = train(cfg)
    print(json.dumps(final))
    # The return value is what Hydra sweepers optimise: lower is better.
    return float(final["path_ratio"]) if final.get("path_ratio") else float("inf")


def main() -> None:
    run_hydra(_hydra_main, PROG)  # a command line Hydra cannot compose: one line too, status 2


if __name__ == "__main__":
    main()
