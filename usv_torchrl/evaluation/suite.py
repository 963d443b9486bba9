"""Held-out evaluation suite: one policy, many maps at once (zero-shot planning).

Every map gets one boat in a single batched ``USVEnv`` (``map_sampling="fixed"``, one map per
boat), all boats roll out the deterministic policy from their map's start towards its goal, and
each boat's first episode (up to its first ``done``) is scored against the map's reference
shortest path. Definitions of every key: ``docs/metrics.md`` (section "Evaluation suite").

    scenarios = generated_suite(200, seed=2026)            # or load_scenario_dir("maps/")
    result = suite_evaluation(actor, scenarios, env_options, policy_name="improved_ddpg")
    result.aggregate["success_rate"], result.per_map[0]["path_ratio"]

Named suites (``conf/suite/<name>.yaml``, the ``suite`` node of ``evaluate``): :func:`suite_maps`
reads one, shipped scenario files (``files``, e.g. the Imazu cases) or maps generated from a fixed
seed (``generator``: ``obstacles``, ``traffic`` or ``currents``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
import yaml

from usv_torchrl.envs.first_episode import first_done_step, make_suite_env, suite_env_options, suite_rollout
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.evaluation.encounters import episode_encounters
from usv_torchrl.evaluation.greedy import clearance_function
from usv_torchrl.evaluation.paths import json_float, path_clearance, segment_lengths
from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import NoPathError, Scenario
from usv_torchrl.scenario.currents import CURRENT_SEED_TAG, random_current
from usv_torchrl.scenario.generator import random_scenarios
from usv_torchrl.scenario.ranges import section_keys
from usv_torchrl.scenario.traffic import TRAFFIC_SEED_TAG, random_traffic

__all__ = [
    "OUTCOMES",
    "PER_MAP_KEYS",
    "AGGREGATE_KEYS",
    "SuiteResult",
    "TRAFFIC_AGGREGATE_KEYS",
    "TRAFFIC_PER_MAP_KEYS",
    "suite_env_options",
    "make_suite_env",
    "suite_evaluation",
    "suite_rollout",
    "first_episode_tracks",
    "reference_suite",
    "aggregate_metrics",
    "traffic_aggregate",
    "generated_suite",
    "traffic_suite",
    "current_suite",
    "suite_maps",
    "SUITE_GENERATORS",
    "first_done_step",
    "load_scenario_dir",
    "still_water",
]

#: values of a per-map ``outcome``
OUTCOMES = ("success", "collision", "timeout")

#: keys of every per-map dict
PER_MAP_KEYS = (
    "scenario", "outcome", "success", "collision", "timeout", "steps", "path_length",
    "reference_length", "path_ratio", "min_clearance", "mean_abs_heading_change_deg",
    "max_heading_change_deg", "final_goal_distance", "n_obstacles",
)

#: per-map keys added when the maps have vessels (``docs/metrics.md``, "Encounters")
TRAFFIC_PER_MAP_KEYS = ("vessel_collision", "n_encounters", "compliant_encounters", "near_misses", "encounters")
#: aggregate keys added when the maps have vessels
TRAFFIC_AGGREGATE_KEYS = ("vessel_collision_rate", "encounters", "colregs_compliance_rate", "near_miss_rate")

#: keys of every aggregate dict
AGGREGATE_KEYS = (
    "policy", "maps", "successes", "collisions", "timeouts", "success_rate", "collision_rate",
    "timeout_rate", "median_path_ratio", "p90_path_ratio", "mean_path_ratio", "max_path_ratio",
    "mean_abs_heading_change_deg", "max_heading_change_deg", "mean_steps_success",
    "mean_min_clearance_success", "mean_reference_length",
)

SCENARIO_SUFFIXES = (".yaml", ".yml")


@dataclass
class SuiteResult:
    """Per-map metrics, their aggregate, and each map's trajectory ``[T + 1, 2]`` (start first)."""

    per_map: list[dict[str, Any]]
    aggregate: dict[str, Any]
    trajectories: list[np.ndarray]

    @property
    def outcomes(self) -> list[str]:
        """The per-map outcomes, in map order."""
        return [m["outcome"] for m in self.per_map]


# ----------------------------------------------------------------------------------------------
# maps
# ----------------------------------------------------------------------------------------------


def generated_suite(n_maps: int, seed: int, **generator_kwargs) -> list[Scenario]:
    """``n_maps`` seeded random maps named ``heldout_<seed>_<i>`` (``random_scenarios`` kwargs)."""
    if n_maps < 1:
        raise ValueError(f"n_maps must be >= 1, got {n_maps}")
    generator_kwargs.pop("name", None)  # the names identify the suite: always heldout_<seed>_<i>
    return random_scenarios(int(n_maps), int(seed), name=f"heldout_{seed}", **generator_kwargs)


#: ``suite.generator`` values: what a generated suite's maps carry besides static obstacles
SUITE_GENERATORS = ("obstacles", "traffic", "currents")
#: ``suite`` keys that are ``random_scenarios`` arguments (the static part of every generated map)
_MAP_KEYS = ("size", "n_obstacles", "kinds", "radius_range")


def _route(scenario: Scenario) -> np.ndarray:
    """The map's shortest path: the boat's nominal track, on which its traffic and currents are laid."""
    return shortest_path(still_water(scenario))[1]


def _named_maps(n_maps: int, seed: int, prefix: str, map_kwargs: dict) -> list[Scenario]:
    if n_maps < 1:
        raise ValueError(f"n_maps must be >= 1, got {n_maps}")
    map_kwargs = {k: v for k, v in map_kwargs.items() if k != "name"}
    return random_scenarios(int(n_maps), int(seed), name=f"{prefix}_{seed}", **map_kwargs)


def traffic_suite(n_maps: int, seed: int, traffic: Mapping[str, Any] | None = None, **map_kwargs) -> list[Scenario]:
    """``n_maps`` generated maps named ``traffic_<seed>_<i>``, each with ``random_traffic`` vessels
    (keyword arguments ``traffic``) on collision courses with its shortest path."""
    maps = _named_maps(n_maps, seed, "traffic", map_kwargs)
    return [random_traffic(s, [int(seed), i, TRAFFIC_SEED_TAG], track=_route(s), **(traffic or {}))
            for i, s in enumerate(maps)]


def current_suite(n_maps: int, seed: int, current: Mapping[str, Any] | None = None, **map_kwargs) -> list[Scenario]:
    """``n_maps`` generated maps named ``currents_<seed>_<i>``, each with a ``random_current``
    (keyword arguments ``current``) whose vortices sit on its shortest path."""
    maps = _named_maps(n_maps, seed, "currents", map_kwargs)
    return [random_current(s, [int(seed), i, CURRENT_SEED_TAG], track=_route(s), **(current or {}))
            for i, s in enumerate(maps)]


def _generator_kwargs(value: Any, key: str, function) -> dict[str, Any]:
    """``suite.<key>``: a mapping of ``function``'s keyword arguments (the suite sets seed and track)."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"suite.{key} must be a mapping of {function.__name__} arguments, got {value!r}")
    allowed = section_keys(function)
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ValueError(f"suite.{key}.{unknown[0]}: unknown key ({function.__name__} takes {', '.join(allowed)})")
    return dict(value)


def named_suite_config(name: str, n_maps: int | None = None, seed: int | None = None) -> dict[str, Any]:
    """The ``suite`` node of a named suite as a plain mapping: ``conf/suite/<name>.yaml``, read as
    ``evaluate suite=<name>`` reads it (for :func:`suite_maps`). ``n_maps`` and ``seed`` (None: the
    file's) replace a generated suite's (``suite.n_maps=``, ``suite.seed=``); a suite of shipped
    files keeps all its maps."""
    path = conf_dir() / "suite" / f"{name}.yaml"
    config = yaml.safe_load(path.read_text())
    if config.get("generator"):
        config["n_maps"] = config["n_maps"] if n_maps is None else int(n_maps)
        config["seed"] = config["seed"] if seed is None else int(seed)
    return config


def suite_maps(suite: Mapping[str, Any]) -> list[Scenario]:
    """The maps of a suite config (``SuiteConfig`` as a mapping; ``conf/suite/<name>.yaml``).

    ``files``: every scenario file of ``conf_dir() / files`` (:func:`load_scenario_dir`);
    ``generator``: ``n_maps`` maps from ``seed`` (:func:`generated_suite`, :func:`traffic_suite`,
    :func:`current_suite`). A ``ValueError`` names the ``suite.<key>`` at fault.
    """
    name = suite.get("name") or "generated"
    files = suite.get("files")
    # a mapping that leaves the key out means what SuiteConfig's default means
    generator = suite.get("generator", None if files else "obstacles")
    n_maps = int(suite.get("n_maps") or 0)
    if bool(files) == bool(generator):
        raise ValueError(f"suite {name}: give suite.files (shipped scenario files) or suite.generator "
                         f"(generated maps), {'not both' if files else 'one of them'}")
    for key, needs in (("traffic", "traffic"), ("current", "currents")):
        if suite.get(key) is not None and generator != needs:
            raise ValueError(f"suite.{key} only applies to suite.generator={needs} (suite {name} has "
                             f"{'files' if files else f'generator={generator}'})")
    if files:
        if n_maps:
            raise ValueError(f"suite.n_maps= only applies to generated suites: suite {name} is the files of "
                             f"{conf_dir() / files}")
        return load_scenario_dir(conf_dir() / files)
    if generator not in SUITE_GENERATORS:
        raise ValueError(f"suite.generator must be one of {', '.join(SUITE_GENERATORS)}, got {generator!r}")
    if n_maps < 1:
        raise ValueError(f"suite {name}: suite.n_maps must be >= 1, got {n_maps}")
    seed = int(suite.get("seed", 2026))
    kw = {k: suite[k] for k in _MAP_KEYS if suite.get(k) is not None}
    if generator == "traffic":
        return traffic_suite(n_maps, seed, _generator_kwargs(suite.get("traffic"), "traffic", random_traffic), **kw)
    if generator == "currents":
        return current_suite(n_maps, seed, _generator_kwargs(suite.get("current"), "current", random_current), **kw)
    return generated_suite(n_maps, seed, **kw)


def load_scenario_dir(path: str | Path) -> list[Scenario]:
    """Every ``*.yaml`` / ``*.yml`` scenario in ``path``, sorted by file name.

    A file without a ``name`` is named after its stem. Raises ``FileNotFoundError`` naming the
    directory when it is missing or holds no scenario file, and ``ScenarioError`` naming the
    file for an invalid one.
    """
    d = Path(path)
    if not d.is_dir():
        what = "is not a directory" if d.exists() else "does not exist"
        raise FileNotFoundError(f"scenario_dir {str(path)!r} {what}")
    files = sorted((p for p in d.iterdir() if p.is_file() and p.suffix.lower() in SCENARIO_SUFFIXES),
                   key=lambda p: p.name)
    if not files:
        raise FileNotFoundError(f"scenario_dir {str(path)!r} holds no scenario file (*.yaml, *.yml)")
    out = []
    for f in files:
        s = Scenario.from_yaml(f)
        out.append(s if s.name is not None else dataclasses.replace(s, name=f.stem))
    return out


# ----------------------------------------------------------------------------------------------
# rollout
# ----------------------------------------------------------------------------------------------


def still_water(scenario: Scenario) -> Scenario:
    """``scenario`` without vessels and current: what the reference planner reads, so that its cache
    serves a map with and without traffic alike."""
    if not scenario.vessels and scenario.current is None:
        return scenario
    return dataclasses.replace(scenario, vessels=(), current=None)


def _reference(scenario: Scenario) -> tuple[float | None, np.ndarray | None]:
    try:
        length, points = shortest_path(still_water(scenario))
    except NoPathError:
        return None, None
    return float(length), points


def _min_clearance(scenario: Scenario, points: np.ndarray) -> float | None:
    return json_float(path_clearance(points, clearance_function(scenario)))


def _polyline_length(points: np.ndarray) -> float:
    return float(segment_lengths(points).sum()) if len(points) > 1 else 0.0


@torch.no_grad()
def suite_evaluation(
    policy,
    scenarios: Sequence[Scenario],
    env_options: dict[str, Any],
    max_steps: int | None = None,
    device: str | torch.device = "cpu",
    *,
    policy_name: str = "policy",
    observation_dim: int | None = None,
    env: USVEnv | None = None,
) -> SuiteResult:
    """Roll ``policy`` out deterministically on every map of ``scenarios`` at once and score it.

    ``policy`` reads ``observation`` (and ``direction``, all 0) and writes ``action``;
    ``env_options`` are ``USVEnv`` options (the observation layout must match the policy's;
    pass ``observation_dim`` to have a mismatch reported clearly). ``max_steps`` overrides the
    env's episode length; ``env`` reuses an env from :func:`make_suite_env` built with the same
    arguments. Each boat is scored on its first episode only: success, collision or timeout,
    exactly as :func:`usv_torchrl.evaluation.greedy.greedy_evaluation` reads a rollout.
    """
    scenarios = list(scenarios)
    if env is None:
        env = make_suite_env(scenarios, env_options, max_steps, device)
    elif env.batch_size[0] != len(scenarios):
        raise ValueError(f"env has {env.batch_size[0]} boats for {len(scenarios)} maps")
    if observation_dim is not None and int(observation_dim) != env.observation_dim:
        raise ValueError(
            f"the policy expects observations of size {int(observation_dim)} but these env options "
            f"give {env.observation_dim} (k_nearest={env.config.k_nearest}); a policy trained with "
            "k_nearest='all' only fits maps with its training map's obstacle count"
        )
    td, ep = suite_rollout(policy, env)

    per_map, trajectories = [], []
    for i, s in enumerate(scenarios):  # post-processing only: planner and clearance per map
        last = int(ep["last"][i])
        traj = np.concatenate([np.asarray(s.start, float)[None], ep["positions"][i, : last + 1]], 0)
        success, collision = bool(ep["success"][i]), bool(ep["collision"][i])
        outcome = "success" if success else "collision" if collision else "timeout"
        goal = np.asarray(s.goal, float)
        # The boat stops on the edge of the goal disk: the plan ends at the goal itself.
        plan = np.concatenate([traj, goal[None]], 0) if success else traj
        ref_len, _ = _reference(s)
        length = _polyline_length(plan) if success else None
        ratio = length / ref_len if success and ref_len else None
        per_map.append({
            "scenario": s.name or f"map_{i}",
            "outcome": outcome,
            "success": success,
            "collision": collision,
            "timeout": outcome == "timeout",
            "steps": last + 1,
            "path_length": json_float(length),
            "reference_length": json_float(ref_len),
            "path_ratio": json_float(ratio),
            "min_clearance": _min_clearance(s, plan),
            "mean_abs_heading_change_deg": json_float(ep["mean_dpsi_deg"][i]),
            "max_heading_change_deg": json_float(ep["max_dpsi_deg"][i]),
            "final_goal_distance": json_float(np.linalg.norm(traj[-1] - goal)),
            "n_obstacles": s.n_obstacles,
        })
        trajectories.append(traj)
    aggregate = aggregate_metrics(per_map, policy_name)
    if env.n_vessels:
        _add_encounters(per_map, td, ep, scenarios, env.limits.dt)
        aggregate.update(traffic_aggregate(per_map))
    aggregate["max_steps"] = int(env.config.max_steps)
    return SuiteResult(per_map, aggregate, trajectories)


def first_episode_tracks(td, ep: dict, scenarios: Sequence[Scenario]):
    """Per map ``i`` of a suite rollout (``suite_rollout``'s ``(td, ep)``), the tracks of its first
    episode, reset state first: ``(i, position [T, 2], heading [T] (rad), vessels [T, V, 2],
    radius [V])`` with ``V`` the map's vessels (possibly none), as ``episode_encounters`` takes them."""
    nxt = td.get("next")
    vessels = torch.cat((td.get("vessel_position")[:, :1], nxt.get("vessel_position")), 1).cpu()  # [N, T + 1, V, 2]
    heading = torch.cat((td.get("heading")[:, :1], nxt.get("heading")), 1)[..., 0].cpu()  # [N, T + 1]
    position = torch.cat((td.get("position")[:, :1], nxt.get("position")), 1).cpu()
    for i, s in enumerate(scenarios):
        t, v = int(ep["last"][i]) + 2, len(s.vessels)
        yield i, position[i, :t], heading[i, :t], vessels[i, :t, :v], torch.tensor([x.radius for x in s.vessels])


def _add_encounters(per_map: list[dict], td, ep: dict, scenarios: Sequence[Scenario], dt: float) -> None:
    """Each map's COLREG encounters over its first episode (``TRAFFIC_PER_MAP_KEYS``)."""
    hit = td.get("next").get("vessel_collision")[..., 0].cpu()
    for i, position, heading, vessels, radius in first_episode_tracks(td, ep, scenarios):
        last = int(ep["last"][i])
        found = [] if radius.numel() == 0 else episode_encounters(position, heading, vessels, radius, dt=dt)
        per_map[i].update(
            vessel_collision=bool(hit[i, last]) and bool(ep["collision"][i]),
            n_encounters=len(found),
            compliant_encounters=sum(bool(e["compliant"]) for e in found),
            near_misses=sum(e["near_miss"] for e in found),
            encounters=found,
        )


def traffic_aggregate(per_map: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The suite's traffic figures (``TRAFFIC_AGGREGATE_KEYS``) from per-map dicts that have them."""
    n = len(per_map)
    encounters = sum(m["n_encounters"] for m in per_map)
    return {
        "vessel_collision_rate": sum(m["vessel_collision"] for m in per_map) / n,
        "encounters": encounters,
        "colregs_compliance_rate": (sum(m["compliant_encounters"] for m in per_map) / encounters
                                    if encounters else None),
        "near_miss_rate": sum(m["near_misses"] for m in per_map) / encounters if encounters else None,
    }


def reference_suite(scenarios: Sequence[Scenario], policy_name: str = "shortest_path") -> SuiteResult:
    """The reference planner as a suite: every plan is the shortest path (ratio 1, the lower bound).

    No boat is simulated, so ``steps`` is the number of polyline segments and the heading-change
    keys are ``None``. A map with no path (impossible for validated scenarios) is a timeout.
    """
    per_map, trajectories = [], []
    for i, s in enumerate(scenarios):
        ref_len, points = _reference(s)
        success = points is not None
        pts = points if success else np.asarray([s.start], float)
        per_map.append({
            "scenario": s.name or f"map_{i}",
            "outcome": "success" if success else "timeout",
            "success": success,
            "collision": False,
            "timeout": not success,
            "steps": len(pts) - 1,
            "path_length": json_float(ref_len),
            "reference_length": json_float(ref_len),
            "path_ratio": 1.0 if success and ref_len else None,
            "min_clearance": _min_clearance(s, pts),
            "mean_abs_heading_change_deg": None,
            "max_heading_change_deg": None,
            "final_goal_distance": 0.0 if success else json_float(s.straight_line_length),
            "n_obstacles": s.n_obstacles,
        })
        trajectories.append(pts)
    aggregate = aggregate_metrics(per_map, policy_name)
    aggregate["max_steps"] = None
    return SuiteResult(per_map, aggregate, trajectories)


# ----------------------------------------------------------------------------------------------
# aggregate
# ----------------------------------------------------------------------------------------------


def _mean(values) -> float | None:
    v = [x for x in values if x is not None]
    return json_float(np.mean(v)) if v else None


def aggregate_metrics(per_map: Sequence[dict[str, Any]], policy_name: str = "policy") -> dict[str, Any]:
    """Suite-level summary of per-map dicts (keys :data:`AGGREGATE_KEYS`, see ``docs/metrics.md``)."""
    n = len(per_map)
    if n == 0:
        raise ValueError("no per-map results to aggregate")
    counts = {o: sum(m["outcome"] == o for m in per_map) for o in OUTCOMES}
    wins = [m for m in per_map if m["success"]]
    ratios = np.asarray([m["path_ratio"] for m in wins if m["path_ratio"] is not None], float)
    has = ratios.size > 0
    return {
        "policy": str(policy_name),
        "maps": n,
        "successes": counts["success"],
        "collisions": counts["collision"],
        "timeouts": counts["timeout"],
        "success_rate": counts["success"] / n,
        "collision_rate": counts["collision"] / n,
        "timeout_rate": counts["timeout"] / n,
        "median_path_ratio": json_float(np.median(ratios)) if has else None,
        "p90_path_ratio": json_float(np.percentile(ratios, 90)) if has else None,
        "mean_path_ratio": json_float(ratios.mean()) if has else None,
        "max_path_ratio": json_float(ratios.max()) if has else None,
        "mean_abs_heading_change_deg": _mean(m["mean_abs_heading_change_deg"] for m in per_map),
        "max_heading_change_deg": json_float(max(
            (m["max_heading_change_deg"] for m in per_map if m["max_heading_change_deg"] is not None),
            default=None)),
        "mean_steps_success": _mean(m["steps"] for m in wins),
        "mean_min_clearance_success": _mean(m["min_clearance"] for m in wins),
        "mean_reference_length": _mean(m["reference_length"] for m in per_map),
    }
