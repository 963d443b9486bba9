"""Evaluate a saved policy on any scenario: greedy rollouts from both ends, joined path, metrics.

    python -m usv_torchrl.evaluate checkpoint=outputs/.../checkpoints/last.pt scenario_file=my_map.yaml
    python -m usv_torchrl.evaluate checkpoint=outputs/<run dir>          # its own scenario

Writes ``eval.json`` and ``path.png`` into the run directory (Hydra's output directory, or
``out_dir=``) and prints the same JSON object as the last line of stdout.

Held-out suite (one boat per map, start -> goal, all maps in one batched env; see
``usv_torchrl/evaluation/suite.py`` and ``docs/metrics.md``):

    python -m usv_torchrl.evaluate checkpoint=RUN scenario_dir=maps/     # every *.yaml in maps/
    python -m usv_torchrl.evaluate checkpoint=RUN suite.n_maps=200       # generated maps
    python -m usv_torchrl.evaluate checkpoint=apf suite.n_maps=200       # potential-field baseline
    python -m usv_torchrl.evaluate checkpoint=apf_route suite.n_maps=200 # the same, steering along the planned route
    python -m usv_torchrl.evaluate checkpoint=path_follower suite.n_maps=200   # shortest path + pure pursuit
    python -m usv_torchrl.evaluate checkpoint=shortest_path scenario_dir=maps/   # the lower bound

Named suites are the config group ``conf/suite/<name>.yaml`` (``suite=<name>``; the default,
``generated``, is the generated static maps above, off until ``suite.n_maps`` > 0):

    python -m usv_torchrl.evaluate checkpoint=RUN suite=imazu      # the 22 Imazu encounter cases (shipped files)
    python -m usv_torchrl.evaluate checkpoint=RUN suite=traffic    # 200 maps with 2-8 vessels (seed 2027)
    python -m usv_torchrl.evaluate checkpoint=RUN suite=currents   # 100 maps with vortex currents (seed 2028)
    python -m usv_torchrl.evaluate checkpoint=RUN suite=traffic suite.n_maps=20   # the first 20 of them

A shipped suite is ``conf/suite/<name>.yaml`` with ``name: <name>`` and ``files: suites/<name>``
(a folder of ``usv_torchrl.resources.conf_dir()``); a generated one names its ``generator``
(``obstacles``, ``traffic``, ``currents``) and seed. Each writes ``suite/per_map.json``,
``suite/aggregate.json`` and ``suite/contact_sheet.png`` (with the vessels' tracks over each
episode) and prints the aggregate JSON as the last line of stdout; the aggregate always has the
traffic keys (``near_miss_rate``, ``colregs_compliance_rate``, ...: None on maps without vessels).
``checkpoint`` is a training checkpoint (or its run directory), an exported actor file
(``EXPORTED_ACTOR_FORMAT``), or ``apf`` / ``apf_route`` / ``path_follower`` / ``shortest_path``;
these need maps (``scenario_file`` alone makes a one-map suite).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Sequence

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from usv_torchrl.algorithms import algorithm_class
from usv_torchrl.cli import exit_on_user_error, run_hydra
from usv_torchrl.config import EvalConfig, env_options, register_configs
from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS, PotentialFieldPolicy
from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS, traffic_env_options, traffic_policy
from usv_torchrl.errors import CheckpointError, ConfigError
from usv_torchrl.evaluation.greedy import greedy_evaluation
from usv_torchrl.evaluation.suite import (
    TRAFFIC_AGGREGATE_KEYS,
    load_scenario_dir,
    make_suite_env,
    reference_suite,
    suite_evaluation,
    suite_maps,
)
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Scenario
from usv_torchrl.training.checkpoint import load_checkpoint, resolve_checkpoint, trusting_checkpoints
from usv_torchrl.training.factories import CONF_DIR, load_config

#: ``format`` of an exported actor file: a training checkpoint minus optimizer, buffer and
#: collector state, with the actor's weights under ``"actor"``.
EXPORTED_ACTOR_FORMAT = "usv_torchrl.actor/1"
_EXPORTED_KEYS = ("config", "observation_dim", "env_options", "actor")

#: ``checkpoint=`` names that are built-in planners, not files.
BUILTIN_POLICIES = ("apf", "apf_route", "path_follower", "shortest_path", *TRAFFIC_BUILTINS)
#: the built-ins that read the observation, so ``k_nearest=`` sets how many obstacles they see
POTENTIAL_FIELD_BUILTINS = ("apf", "apf_route")
_K_NEAREST_ERROR = ("k_nearest= only applies to checkpoint=apf / apf_route: a trained actor's "
                    "observation layout is fixed by its checkpoint")
#: obstacles the potential-field baseline observes unless ``k_nearest=`` says otherwise
APF_K_NEAREST = 8

#: files a suite evaluation writes under ``<out_dir>/suite/``
SUITE_FILES = ("per_map.json", "aggregate.json", "contact_sheet.png")


def _exported_as_checkpoint(state: dict[str, Any], source: str) -> dict[str, Any]:
    """An exported actor file in the layout of a training checkpoint (actor under ``algorithm``)."""
    fmt = state["format"]
    if fmt != EXPORTED_ACTOR_FORMAT:
        raise CheckpointError(f"{source}: unsupported actor file format {fmt!r} (this version reads "
                              f"{EXPORTED_ACTOR_FORMAT!r})")
    missing = [k for k in _EXPORTED_KEYS if k not in state]
    if missing or "algo" not in state["config"]:
        raise CheckpointError(f"{source}: actor file ({fmt}) lacks {missing or ['config.algo']}")
    family = state["config"]["algo"].get("family", "ddpg")
    algorithm = algorithm_class(family).algorithm_state_from_actor(state["actor"])
    return {**state, "algorithm": algorithm}


def actor_state(checkpoint: str | Path) -> dict[str, Any]:
    """The checkpoint's contents in the layout of a training checkpoint (an exported actor file
    converted), checked to hold an actor: its env options, config and weights, no actor built."""
    state = load_checkpoint(checkpoint)  # safe unless trusting_checkpoints(); header checked
    source = str(resolve_checkpoint(checkpoint))
    if "format" in state:
        return _exported_as_checkpoint(state, source)
    if "algorithm" not in state or "algo" not in (state.get("config") or {}):
        raise CheckpointError(f"{source}: holds no actor (neither a training checkpoint nor an actor file)")
    return state


def load_actor(checkpoint: str | Path, device: str = "cpu"):
    """The deterministic actor of a checkpoint, and the checkpoint itself (its env options too).

    ``checkpoint`` is a training checkpoint, a run directory, or an exported actor file
    (``EXPORTED_ACTOR_FORMAT``; returned in the layout of a training checkpoint).
    """
    state = actor_state(checkpoint)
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
    guidance_margin: float | None = None,
) -> dict[str, Any]:
    """Evaluate ``checkpoint`` on ``scenario`` (default: its training scenario); write files if ``out_dir``.

    ``guidance_margin`` sets a route-guided actor's route margin (None: its own).
    """
    actor, state = load_actor(checkpoint, device)
    if scenario is None:
        if state.get("scenario") is None:  # an exported actor file may carry no map
            raise ConfigError(f"{checkpoint} holds no training scenario: give scenario_file=, "
                              "scenario_dir=, suite=NAME or suite.n_maps=")
        scenario = Scenario.from_dict(state["scenario"], source=f"{checkpoint} (training scenario)")
    options = with_guidance_margin(dict(state["env_options"]), guidance_margin)
    default_radius = state["config"].get("eval", {}).get("meet_radius", EvalConfig.meet_radius)
    radius = meet_radius if meet_radius is not None else default_radius
    result = greedy_evaluation(actor, scenario, options, radius, max_steps, device)
    metrics = dict(result.metrics, checkpoint=str(checkpoint), algo=state["config"]["algo"]["name"])
    if out_dir is not None:
        from usv_torchrl.plotting.run_figures import path_figure  # lazy: matplotlib

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        metrics["figure"] = str(path_figure(scenario, result, out / "path.png"))
        (out / "eval.json").write_text(json.dumps(metrics, indent=2))
    return metrics


# ----------------------------------------------------------------------------------------------
# held-out suite
# ----------------------------------------------------------------------------------------------


def default_env_options(k_nearest: int | None = None) -> dict[str, Any]:
    """The training defaults' ``USVEnv`` options (for planners that have no checkpoint)."""
    options = env_options(load_config().env)
    options["k_nearest"] = APF_K_NEAREST if k_nearest is None else int(k_nearest)
    return options


def _as_mapping(suite: Any) -> dict[str, Any]:
    if OmegaConf.is_config(suite):
        return OmegaConf.to_container(suite, resolve=True)
    if dataclasses.is_dataclass(suite):
        return dataclasses.asdict(suite)
    return dict(suite or {})


def _suite_asked(suite: dict[str, Any]) -> str | None:
    """How the command line asked for ``suite``: ``suite=<name>``, ``suite.n_maps=`` or None (off)."""
    n_maps = int(suite.get("n_maps") or 0)
    if n_maps < 0:
        raise ValueError(f"suite.n_maps must be >= 0 (0: off), got {n_maps}")
    name = suite.get("name") or "generated"
    if name != "generated" or suite.get("files"):
        return f"suite={name}"
    return "suite.n_maps=" if n_maps else None


def suite_scenarios(
    scenario_file: str | None = None,
    scenario_dir: str | None = None,
    suite: Any = None,
) -> list[Scenario] | None:
    """The maps of a suite run: ``scenario_dir``'s files, or the ``suite`` config's maps.

    ``suite`` is a ``SuiteConfig`` (or mapping; ``conf/suite/<name>.yaml``): a named suite
    (``suite=imazu|traffic|currents``) is always on, the default ``generated`` one when
    ``n_maps > 0`` (:func:`usv_torchrl.evaluation.suite.suite_maps` reads both). ``None`` when
    nothing is asked for (single-scenario mode). Asking for two sources, or for a suite together
    with ``scenario_file``, is a ``ValueError``.
    """
    suite = _as_mapping(suite)
    on = _suite_asked(suite)
    asked = [label for label, wanted in (("scenario_dir=", bool(scenario_dir)), (on, bool(on))) if wanted]
    if len(asked) > 1:
        raise ValueError(f"give either scenario_dir= or {on}, not both")
    if asked and scenario_file:
        raise ValueError(f"scenario_file= evaluates one map and cannot be combined with {asked[0]} "
                         "(a suite); drop one of them")
    if scenario_dir:
        return load_scenario_dir(scenario_dir)
    if on:
        return suite_maps(suite)
    return None


def with_guidance_margin(options: dict[str, Any], guidance_margin: float | None) -> dict[str, Any]:
    """``options`` with the planned route's margin set to ``guidance_margin`` where they guide by a route.

    A suite's maps may need another margin than the training maps (``suite.guidance_margin``: the
    real-waters coasts run along the route for hundreds of metres); ``None`` keeps the policy's
    own. Options without route guidance plan no route and are returned unchanged.
    """
    if guidance_margin is None or options.get("guidance") != "route":
        return options
    return dict(options, guidance_margin=float(guidance_margin))


def _builtin_env_options(checkpoint: str, k_nearest: int | None = None) -> dict[str, Any]:
    """The ``USVEnv`` options a simulated built-in planner sails with (not ``shortest_path``)."""
    options = default_env_options(k_nearest)
    if checkpoint == "apf_route":
        # on the route-guided observation (the goal features point along the planned route): the
        # prior of the route-guided generalist
        return dict(options, guidance="route")
    if checkpoint in TRAFFIC_BUILTINS:
        return traffic_env_options(checkpoint, options)
    return options  # apf (sees what a local actor sees), path_follower (plans its own path)


def route_guided(checkpoint: str) -> bool:
    """Whether ``checkpoint`` (a built-in's name or a file) steers along a planned route."""
    if checkpoint == "shortest_path":
        return False
    options = _builtin_env_options(checkpoint) if checkpoint in BUILTIN_POLICIES else \
        actor_state(checkpoint)["env_options"]
    return options.get("guidance") == "route"


def _suite_policy(checkpoint: str, scenarios: Sequence[Scenario], max_steps, device, k_nearest,
                  guidance_margin: float | None = None):
    """``(policy, env, policy_name)`` for a learned actor or ``apf``, the env built for the suite."""
    if checkpoint in BUILTIN_POLICIES:
        options = with_guidance_margin(_builtin_env_options(checkpoint, k_nearest), guidance_margin)
        env = make_suite_env(scenarios, options, max_steps, device)
        if checkpoint in POTENTIAL_FIELD_BUILTINS:
            # apf_route with the gains tuned for the route-guided observation
            gains = ROUTE_GUIDED_GAINS if checkpoint == "apf_route" else {}
            return PotentialFieldPolicy.from_env(env, **gains), env, checkpoint
        if checkpoint in TRAFFIC_BUILTINS:
            # The traffic baselines (controllers/traffic.py): they see the vessels.
            return traffic_policy(checkpoint, env), env, checkpoint
        # The classical stack: the shortest path on the grown map, tracked by pure pursuit (it knows the map).
        return PathFollowerPolicy.from_env(env), env, "path_follower"
    if k_nearest is not None:
        raise ValueError(_K_NEAREST_ERROR)
    actor, state = load_actor(checkpoint, device)
    options = with_guidance_margin(dict(state["env_options"]), guidance_margin)
    env = make_suite_env(scenarios, options, max_steps, device)
    dim = int(state["observation_dim"])
    if dim != env.observation_dim:
        raise CheckpointError(
            f"{checkpoint}: the actor expects observations of size {dim} but its env options give "
            f"{env.observation_dim} on these maps (k_nearest={env.config.k_nearest}); an actor trained "
            "with k_nearest='all' only fits maps with its training map's obstacle count"
        )
    name = state["config"]["algo"].get("name") or Path(str(checkpoint)).stem
    return actor, env, name


def _suite_labels(result) -> list[str]:
    """Contact-sheet panel titles: the map name, with the path ratio of a success."""
    out = []
    for m in result.per_map:
        ratio = m["path_ratio"]
        out.append(f"{m['scenario']}  {ratio:.2f}" if ratio is not None else m["scenario"])
    return out


def evaluate_suite(
    checkpoint: str | Path,
    scenarios: Sequence[Scenario],
    out_dir: str | Path | None = None,
    max_steps: int | None = None,
    device: str = "cpu",
    k_nearest: int | None = None,
    source: str | None = None,
    guidance_margin: float | None = None,
):
    """Evaluate ``checkpoint`` (a file, ``apf`` or ``shortest_path``) on every map of ``scenarios``.

    ``guidance_margin`` sets the planned route's margin of a route-guided policy (None: its own;
    see :func:`with_guidance_margin`). Returns the
    :class:`~usv_torchrl.evaluation.suite.SuiteResult`; its aggregate also names the
    ``checkpoint``, the maps' ``source`` and the route margin the policy sailed by
    (``guidance_margin``, None without a route). With ``out_dir``, writes ``SUITE_FILES`` under
    ``<out_dir>/suite/`` (the aggregate then lists them under ``files``).
    """
    scenarios = list(scenarios)
    name = str(checkpoint)
    margin = None
    if name == "shortest_path":
        if k_nearest is not None:
            raise ValueError("k_nearest= only applies to checkpoint=apf")
        result = reference_suite(scenarios)
        dt = None
    else:
        policy, env, policy_name = _suite_policy(name, scenarios, max_steps, device, k_nearest, guidance_margin)
        result = suite_evaluation(policy, scenarios, {}, device=device, policy_name=policy_name, env=env)
        dt = env.limits.dt
        margin = env.config.guidance_margin if env.config.guidance == "route" else None
    # Every suite's aggregate has the traffic keys (None where the maps have no vessels, and for
    # shortest_path, which simulates nobody), so suites compare key by key.
    for key in TRAFFIC_AGGREGATE_KEYS:
        result.aggregate.setdefault(key, None)
    result.aggregate.update(checkpoint=name, source=source, guidance_margin=margin)
    if out_dir is not None:
        from usv_torchrl.plotting import plot_contact_sheet  # lazy: matplotlib

        out = Path(out_dir) / "suite"
        out.mkdir(parents=True, exist_ok=True)
        per_map_file, aggregate_file, sheet_file = (out / f for f in SUITE_FILES)
        title = f"{result.aggregate['policy']} on {len(scenarios)} maps"
        # the vessels' tracks over each boat's episode (the reference is not simulated: 30 s tracks)
        seconds = None if name == "shortest_path" else [m["steps"] * dt for m in result.per_map]
        plot_contact_sheet(scenarios, result.trajectories, result.outcomes, sheet_file, title=title,
                           labels=_suite_labels(result), vessel_seconds=seconds)
        result.aggregate["files"] = {"per_map": str(per_map_file), "aggregate": str(aggregate_file),
                                     "contact_sheet": str(sheet_file)}
        per_map_file.write_text(json.dumps(result.per_map, indent=2))
        aggregate_file.write_text(json.dumps(result.aggregate, indent=2))
    return result


def _suite_max_steps(cfg) -> int | None:
    """The rollout length of a suite run: ``max_steps=``, else the suite's own (``suite.max_steps``)."""
    return cfg.max_steps if cfg.max_steps is not None else cfg.suite.max_steps


def _guidance_margin(cfg) -> float | None:
    """The route margin of a run: ``guidance_margin=``, else the suite's (``suite.guidance_margin``).

    ``guidance_margin=`` for a policy that plans no route is an error, not ignored; the suite's
    own margin applies to the route-guided policies among those a suite is run with.
    """
    if cfg.guidance_margin is None:
        return cfg.suite.guidance_margin
    if not cfg.guidance_margin >= 0:
        raise ConfigError(f"guidance_margin= must be >= 0, got {cfg.guidance_margin!r}")
    if not route_guided(str(cfg.checkpoint)):
        raise ConfigError(f"guidance_margin= only applies to route-guided policies (apf_route, a checkpoint "
                          f"trained with env.guidance=route): checkpoint={cfg.checkpoint} plans no route")
    return float(cfg.guidance_margin)


def _suite_source(cfg) -> str:
    if cfg.scenario_dir:
        return f"scenario_dir={cfg.scenario_dir}"
    s = cfg.suite
    if s.files:
        return f"suite={s.name}: the files of {conf_dir() / s.files}"
    if s.n_maps:
        extra = {"traffic": s.traffic, "currents": s.current}.get(s.generator)
        extra = f" {'traffic' if s.generator == 'traffic' else 'current'}={OmegaConf.to_container(extra)}" \
            if extra is not None else ""
        maps = (f"n_maps={s.n_maps} seed={s.seed} size={list(s.size)} n_obstacles={list(s.n_obstacles)} "
                f"kinds={list(s.kinds)} radius_range={list(s.radius_range)}")
        if s.name == "generated" and s.generator == "obstacles":
            return f"generated: {maps}"  # as before the suite group existed
        return f"suite={s.name}: generated {s.generator} {maps}{extra}"
    return f"scenario_file={cfg.scenario_file}"


register_configs()


#: How the entry point names itself in its one-line errors.
PROG = "usv_torchrl.evaluate"


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="evaluate")
def _hydra_main(cfg: DictConfig) -> None:
    # User errors (bad options, missing or unsafe files) end here as one line on stderr, status 1.
    with exit_on_user_error(PROG), trusting_checkpoints(bool(cfg.trust_checkpoint)):
        if OmegaConf.is_missing(cfg, "checkpoint"):
            raise ConfigError("checkpoint= is required: a checkpoint, a run directory, an actor file, a shipped "
                              "model's name (generalist) or one of " + ", ".join(BUILTIN_POLICIES))
        out_dir = cfg.out_dir or HydraConfig.get().runtime.output_dir
        margin = _guidance_margin(cfg)
        try:
            if cfg.k_nearest is not None and cfg.checkpoint not in POTENTIAL_FIELD_BUILTINS:
                raise ValueError(_K_NEAREST_ERROR)
            scenarios = suite_scenarios(cfg.scenario_file, cfg.scenario_dir, cfg.suite)
            if scenarios is None and cfg.checkpoint in BUILTIN_POLICIES:
                if not cfg.scenario_file:
                    raise ValueError(f"checkpoint={cfg.checkpoint} has no training map: give scenario_dir=, "
                                     "suite=NAME, suite.n_maps= or scenario_file=")
                scenarios = [Scenario.from_yaml(cfg.scenario_file)]
        except (ValueError, FileNotFoundError) as err:
            # Only option checks and map loading run above: their errors are the user's.
            raise ConfigError(str(err)) from err
        if scenarios is not None:
            result = evaluate_suite(cfg.checkpoint, scenarios, out_dir, _suite_max_steps(cfg), cfg.device,
                                    cfg.k_nearest, source=_suite_source(cfg),
                                    guidance_margin=margin)
            print(json.dumps(result.aggregate))
            return
        scenario = Scenario.from_yaml(cfg.scenario_file) if cfg.scenario_file else None
        metrics = evaluate_checkpoint(cfg.checkpoint, scenario, out_dir, cfg.meet_radius, cfg.max_steps,
                                      cfg.device, margin)
        print(json.dumps(metrics))


def main() -> None:
    torch.set_grad_enabled(False)
    run_hydra(_hydra_main, PROG)  # a command line Hydra cannot compose: one line too, status 2


if __name__ == "__main__":
    main()
