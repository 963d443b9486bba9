"""What the single-suite benchmarks share: the options naming a suite and its maps, and a traffic
baseline's env on them (as ``python -m usv_torchrl.evaluate suite=NAME`` builds it)."""

from __future__ import annotations

import argparse

import torch

from usv_torchrl.controllers.traffic import traffic_env_options
from usv_torchrl.envs.first_episode import make_suite_env
from usv_torchrl.evaluate import default_env_options, with_guidance_margin
from usv_torchrl.evaluation.suite import named_suite_config, suite_maps

SUITES = ("traffic", "currents", "imazu")


def add_suite_arguments(parser: argparse.ArgumentParser, choose_suite: bool = True) -> None:
    """``--suite`` (unless ``choose_suite`` is False: the traffic suite), ``--seed``, ``--maps``, ``--threads``."""
    if choose_suite:
        parser.add_argument("--suite", default="traffic", choices=SUITES)
    parser.add_argument("--seed", type=int, default=None, help="a generated suite's maps from this seed")
    parser.add_argument("--maps", type=int, default=None, help="the first N maps of a generated suite")
    parser.add_argument("--threads", type=int, default=1)


def load_suite(args: argparse.Namespace) -> tuple[dict, list]:
    """``(config, maps)`` of the suite the options name; sets the torch threads, no gradients."""
    torch.set_num_threads(args.threads)
    torch.set_grad_enabled(False)
    config = named_suite_config(getattr(args, "suite", "traffic"), args.maps, args.seed)
    return config, suite_maps(config)


def baseline_env(name: str, config: dict, maps: list):
    """The env traffic baseline ``name`` sails ``maps`` in, with the suite's route margin and steps."""
    options = with_guidance_margin(traffic_env_options(name, default_env_options()), config.get("guidance_margin"))
    return make_suite_env(maps, options, config.get("max_steps"))
