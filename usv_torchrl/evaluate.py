"""Evaluate a saved policy on any scenario: greedy rollouts from both ends, joined path, metrics.

    python -m usv_torchrl.evaluate checkpoint=outputs/.../checkpoints/last.pt scenario_file=my_map.yaml
    python -m usv_torchrl.evaluate checkpoint=outputs/<run dir>          # its own scenario

Writes ``eval.json`` and ``path.png`` into the run directory (Hydra's output directory, or
``out_dir=``) and prints the same JSON object as the last line of stdout.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from usv_torchrl.config import register_configs
from usv_torchrl.scenario import Scenario
from usv_torchrl.training.checkpoint import load_checkpoint
from usv_torchrl.training.factories import CONF_DIR

#: Keys every evaluation JSON has (scripts outside this repo rely on them).
EVAL_KEYS = ("success", "path_length", "reference_length", "path_ratio", "min_clearance",
             "max_heading_change_deg", "mode")


def load_actor(checkpoint: str | Path, device: str = "cpu"):
    """The deterministic actor of a checkpoint, and the checkpoint itself (its env options too)."""
    from usv_torchrl.algorithms import algorithm_class

    state = load_checkpoint(checkpoint)
    family = state["config"]["algo"].get("family", "ddpg")
    actor = algorithm_class(family).eval_actor_from_state(state, device)
    actor.eval()
    return actor, state


def evaluate_checkpoint(
    checkpoint: str | Path,
    scenario: Scenario | None = None,
    out_dir: str | Path | None = None,
    meet_radius: float | None = None,
    max_steps: int | None = None,
    device: str = "cpu",
) -> dict[str, Any]:
    """Evaluate ``checkpoint`` on ``scenario`` (default: its training scenario); write files if ``out_dir``."""
    from usv_torchrl.evaluation.greedy import greedy_evaluation

    actor, state = load_actor(checkpoint, device)
    if scenario is None:
        scenario = Scenario.from_dict(state["scenario"], source=f"{checkpoint} (training scenario)")
    options = dict(state["env_options"])
    radius = meet_radius if meet_radius is not None else state["config"]["eval"]["meet_radius"]
    result = greedy_evaluation(actor, scenario, options, radius, max_steps, device)
    metrics = dict(result.metrics, checkpoint=str(checkpoint), algo=state["config"]["algo"]["name"])
    if out_dir is not None:
        from usv_torchrl.plotting import plot_path_on_map

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"forward boat": result.forward, "backward boat": result.backward}
        paths[f"planned ({metrics['mode']})"] = result.path.points  # last: drawn on top
        metrics["figure"] = str(plot_path_on_map(scenario, paths, out / "path.png", title=scenario.name))
        (out / "eval.json").write_text(json.dumps(metrics, indent=2))
    return metrics


register_configs()


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="evaluate")
def _hydra_main(cfg: DictConfig) -> None:
    scenario = Scenario.from_yaml(cfg.scenario_file) if cfg.scenario_file else None
    out_dir = cfg.out_dir or HydraConfig.get().runtime.output_dir
    metrics = evaluate_checkpoint(cfg.checkpoint, scenario, out_dir, cfg.meet_radius, cfg.max_steps, cfg.device)
    print(json.dumps(metrics))


def main() -> None:
    torch.set_grad_enabled(False)
    _hydra_main()


if __name__ == "__main__":
    main()
