"""Training on a distribution of maps: a pool of generated, solvable maps and its curriculum.

``scenario=random`` (``conf/scenario/random.yaml``) holds a ``generator`` section instead of
obstacles. The run builds a pool of ``n_maps`` maps with the seeded generator
(``usv_torchrl.scenario.generator``), every one validated and solvable, and the batched env
draws one map per boat at every reset (``map_sampling="per_reset"``: the maps live as padded
obstacle tensors, a reset is one gather, no Python loop per boat). The pool is ordered by
obstacle count, so a curriculum only has to grow the prefix the env draws from
(``USVEnv.set_map_pool_limit``).

Held-out maps (periodic evaluation, ``usv_torchrl.evaluate`` suites) come from other seeds than
the pool's; :func:`validation_maps` derives them so that they never coincide with a pool map.

A ``traffic`` sub-section (the keyword arguments of ``usv_torchrl.scenario.random_traffic``) adds
seeded vessels to every map, pool and held-out alike, each map's from its own seed; a boat then
meets its map's traffic at every reset. A ``current`` sub-section (the keyword arguments of
``usv_torchrl.scenario.random_current``) gives every map a seeded current the same way (vortices on
the straight line start -> goal, the generator's default track: the pool's maps are not planned
for it), so that a policy can train among the flows of the currents suite.

A ``failure_maps`` sub-section (``{policy: vo_current, share: 0.5}``) fills ``share`` of the pool
with maps that a traffic baseline (``usv_torchrl.controllers.traffic``) fails: further maps of
the same distribution, each sailed by the planner as a suite sails it (start -> goal, facing the
goal, the run's env options), kept where it collides or times out. A learned correction on top of
that planner (the residual actor's prior) then trains where the prior needs one, not only where
it already succeeds.
"""

from __future__ import annotations

import logging
import math
import numbers
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import torch

from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS, traffic_env_options, traffic_policy
from usv_torchrl.envs.first_episode import make_suite_env, suite_rollout
from usv_torchrl.errors import ConfigError
from usv_torchrl.scenario import Scenario, ScenarioError
from usv_torchrl.scenario.currents import CURRENT_SEED_TAG, random_current
from usv_torchrl.scenario.generator import GENERATOR_KINDS, random_scenarios
from usv_torchrl.scenario.ranges import section_keys
from usv_torchrl.scenario.traffic import TRAFFIC_SEED_TAG, random_traffic

__all__ = ["GeneratorConfig", "is_generated", "generator_config", "map_pool", "validation_maps",
           "curriculum_limit", "failure_maps", "planner_failed"]

#: Offset between the pool's seed and the held-out maps' seed (any fixed value works: maps from
#: different SeedSequence roots are independent draws).
VALIDATION_SEED_OFFSET = 1_000_003
#: Offset between the pool's seed and the seed of the first batch of candidates for ``failure_maps``
#: (batch ``j`` uses the seed plus ``j``).
FAILURE_SEED_OFFSET = 2_000_003
#: Candidates sailed at once when searching for ``failure_maps``.
FAILURE_BATCH = 1000
#: Keys of the ``traffic`` and ``current`` sub-sections: the keyword arguments of their generators.
TRAFFIC_KEYS = section_keys(random_traffic)
CURRENT_KEYS = section_keys(random_current)
#: Keys of the ``failure_maps`` sub-section and their defaults.
FAILURE_MAP_DEFAULTS = {"policy": "vo_current", "share": 0.5, "max_candidates": 20000}

log = logging.getLogger(__name__)


@dataclass
class GeneratorConfig:
    """The ``generator`` section of a generated scenario (arguments of ``random_scenario``)."""

    n_maps: int = 2000  # pool size
    seed: int = 0
    size: list = field(default_factory=lambda: [20.0, 20.0])
    n_obstacles: list = field(default_factory=lambda: [20, 40])  # inclusive range per map
    kinds: list = field(default_factory=lambda: list(GENERATOR_KINDS))
    radius_range: list = field(default_factory=lambda: [0.4, 1.5])
    start: Any = None  # None: (1, 1); "random"; or [x, y]
    goal: Any = None  # None: (W - 1, H - 1); "random"; or [x, y]
    clearance: float = 1.0
    goal_radius: float = 0.5
    safety_radius: float = 0.0
    min_passage: float = 0.0  # a route through gaps at least this wide (m); 0: any route
    traffic: Any = None  # None: no vessels; else random_traffic's keyword arguments (TRAFFIC_KEYS)
    current: Any = None  # None: still water; else random_current's keyword arguments (CURRENT_KEYS)
    failure_maps: Any = None  # None: off; else {policy, share, max_candidates} (FAILURE_MAP_DEFAULTS)

    def generator_kwargs(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("n_maps"), d.pop("seed"), d.pop("traffic"), d.pop("current"), d.pop("failure_maps")
        d["size"] = tuple(d["size"])
        d["n_obstacles"] = tuple(d["n_obstacles"])
        d["kinds"] = tuple(d["kinds"])
        d["radius_range"] = tuple(d["radius_range"])
        for k in ("start", "goal"):
            if d[k] is not None and d[k] != "random":
                d[k] = tuple(float(v) for v in d[k])
        return d


    def traffic_kwargs(self) -> dict[str, Any]:
        return _tuples(self.traffic)

    def current_kwargs(self) -> dict[str, Any]:
        return _tuples(self.current)

    def failure_map_options(self) -> dict[str, Any]:
        """``failure_maps`` with its defaults filled in (``{}`` when off)."""
        return {} if self.failure_maps is None else {**FAILURE_MAP_DEFAULTS, **self.failure_maps}


def _tuples(section: dict | None) -> dict[str, Any]:
    """A sub-section's keyword arguments, its lists (ranges from YAML) as the tuples the generators take."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in (section or {}).items()}


def _with_water(cfg: GeneratorConfig, maps: list[Scenario], seed: int) -> list[Scenario]:
    """``maps`` with the seeded traffic of ``cfg.traffic`` and the seeded current of ``cfg.current``
    added (unchanged without them). Map ``i`` draws from ``[seed, i, tag]``: its vessels and its
    current do not change when the other is switched on or off."""
    if cfg.traffic is not None:
        kw = cfg.traffic_kwargs()
        maps = [random_traffic(s, [seed, i, TRAFFIC_SEED_TAG], **kw) for i, s in enumerate(maps)]
    if cfg.current is not None:
        kw = cfg.current_kwargs()
        maps = [random_current(s, [seed, i, CURRENT_SEED_TAG], **kw) for i, s in enumerate(maps)]
    return maps


def is_generated(scenario_cfg: Any) -> bool:
    """Whether a scenario mapping describes a generated pool (a ``generator`` section)."""
    return isinstance(scenario_cfg, dict) and "generator" in scenario_cfg


def generator_config(scenario_cfg: dict, source: str = "conf/scenario/random.yaml") -> GeneratorConfig:
    """Validate the ``generator`` section; errors name the file and the field."""
    section = scenario_cfg.get("generator")
    if not isinstance(section, dict):
        raise ScenarioError("'generator' must be a mapping", source=source, field="generator")
    known = {f.name for f in fields(GeneratorConfig)}
    unknown = sorted(set(section) - known)
    if unknown:
        raise ScenarioError(f"unknown key(s) {unknown}; known: {sorted(known)}", source=source,
                            field=f"generator.{unknown[0]}")
    cfg = GeneratorConfig(**section)
    if not isinstance(cfg.n_maps, int) or cfg.n_maps < 1:
        raise ScenarioError(f"must be a positive int, got {cfg.n_maps!r}", source=source, field="generator.n_maps")
    try:  # the generator's own argument checks, on one map
        random_scenarios(1, seed=cfg.seed, **cfg.generator_kwargs())
    except ScenarioError as e:
        raise ScenarioError(f"no map could be generated: {e.problem}", source=source, field="generator") from e
    except ValueError as e:
        raise ScenarioError(str(e), source=source, field="generator") from e
    for key, allowed in (("traffic", TRAFFIC_KEYS), ("current", CURRENT_KEYS)):
        _check_section(cfg, key, allowed, source)
    _check_failure_maps(cfg, source)
    return cfg


def _known_mapping(value: Any, allowed: tuple[str, ...], field_name: str, source: str) -> bool:
    """Whether sub-section ``value`` is on (None: off); ``ScenarioError`` unless a mapping of ``allowed`` keys."""
    if value is None:
        return False
    if not isinstance(value, dict):
        raise ScenarioError(f"must be a mapping (or null), got {value!r}", source=source, field=field_name)
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ScenarioError(f"unknown key(s) {unknown}; known: {list(allowed)}", source=source,
                            field=f"{field_name}.{unknown[0]}")
    return True


def _check_failure_maps(cfg: GeneratorConfig, source: str) -> None:
    """``generator.failure_maps``: a mapping of ``FAILURE_MAP_DEFAULTS``' keys with valid values."""
    field_name = "generator.failure_maps"
    if not _known_mapping(cfg.failure_maps, tuple(FAILURE_MAP_DEFAULTS), field_name, source):
        return
    options = cfg.failure_map_options()
    if options["policy"] not in TRAFFIC_BUILTINS:
        raise ScenarioError(f"must be one of {list(TRAFFIC_BUILTINS)}, got {options['policy']!r}", source=source,
                            field=f"{field_name}.policy")
    share = options["share"]
    if isinstance(share, bool) or not isinstance(share, numbers.Real) or not 0.0 < share <= 1.0:
        raise ScenarioError(f"must lie in (0, 1], got {share!r}", source=source, field=f"{field_name}.share")
    most = options["max_candidates"]
    if isinstance(most, bool) or not isinstance(most, int) or most < 1:
        raise ScenarioError(f"must be a positive int, got {most!r}", source=source,
                            field=f"{field_name}.max_candidates")


def _check_section(cfg: GeneratorConfig, key: str, allowed: tuple[str, ...], source: str) -> None:
    """``generator.<key>`` (traffic or current): a mapping of known keys that its generator accepts."""
    value = getattr(cfg, key)
    field_name = f"generator.{key}"
    if not _known_mapping(value, allowed, field_name, source):
        return
    only = GeneratorConfig(**{**asdict(cfg), "traffic": None, "current": None, key: value})
    try:  # the generator's own argument checks, on one map
        _with_water(only, random_scenarios(1, seed=cfg.seed, **cfg.generator_kwargs()), cfg.seed)
    except ScenarioError as e:
        raise ScenarioError(f"no {key} could be generated: {e.problem}", source=source, field=field_name) from e
    except ValueError as e:
        raise ScenarioError(str(e), source=source, field=field_name) from e


def map_pool(cfg: GeneratorConfig, name: str = "random", env_options: dict[str, Any] | None = None) -> list[Scenario]:
    """``cfg.n_maps`` solvable maps, ordered by obstacle count (ties: generation order).

    With ``cfg.failure_maps``, ``env_options`` (the run's ``USVEnv`` options) are those the planner
    sails the candidates with (:func:`failure_maps`)."""
    n_failures = round(cfg.failure_map_options().get("share", 0.0) * cfg.n_maps)
    maps = random_scenarios(cfg.n_maps - n_failures, seed=cfg.seed, name=name, **cfg.generator_kwargs())
    maps = _with_water(cfg, maps, cfg.seed)
    if n_failures:
        if env_options is None:
            raise ConfigError("generator.failure_maps needs the run's env options (map_pool(..., env_options=))")
        maps += failure_maps(cfg, n_failures, env_options, name=f"{name}_failure",
                             source=f"conf/scenario/{name}.yaml")
    return sorted(maps, key=lambda s: len(s.obstacles))  # sorted() is stable


@torch.no_grad()
def planner_failed(policy_name: str, maps: list[Scenario], env_options: dict[str, Any]) -> list[bool]:
    """Whether traffic baseline ``policy_name`` fails each of ``maps`` (collides or times out),
    sailed as a suite sails them (``usv_torchrl.envs.first_episode``) with ``env_options`` plus the
    options the planner needs (``traffic_env_options``)."""
    env = make_suite_env(maps, traffic_env_options(policy_name, env_options))
    _, episode = suite_rollout(traffic_policy(policy_name, env), env)
    return [not bool(ok) for ok in episode["success"]]


def failure_maps(cfg: GeneratorConfig, n: int, env_options: dict[str, Any], name: str = "failure",
                 source: str = "conf/scenario/random.yaml") -> list[Scenario]:
    """``n`` maps of ``cfg``'s distribution that ``cfg.failure_maps.policy`` fails (see
    :func:`planner_failed`), searched in batches of ``FAILURE_BATCH`` candidates (batch ``j`` from
    seed ``cfg.seed + FAILURE_SEED_OFFSET + j``, apart from the pool's and the held-out maps').
    Raises ``ScenarioError`` (field ``generator.failure_maps``) when ``max_candidates`` give fewer."""
    options = cfg.failure_map_options()
    policy, most = options["policy"], int(options["max_candidates"])
    found: list[Scenario] = []
    tried, batch = 0, 0
    while len(found) < n and tried < most:
        size = min(FAILURE_BATCH, most - tried)
        seed = cfg.seed + FAILURE_SEED_OFFSET + batch
        candidates = _with_water(cfg, random_scenarios(size, seed=seed, name=f"{name}{batch}",
                                                       **cfg.generator_kwargs()), seed)
        found += [s for s, failed in zip(candidates, planner_failed(policy, candidates, env_options)) if failed]
        tried, batch = tried + size, batch + 1
        log.info("failure maps: %s fails %d of %d candidates so far (%d wanted)", policy, len(found), tried, n)
    if len(found) < n:
        raise ScenarioError(f"{policy} failed {len(found)} of {tried} candidate maps, fewer than the {n} "
                            f"wanted (share x n_maps); raise max_candidates or lower share",
                            source=source, field="generator.failure_maps")
    return found[:n]


def validation_maps(cfg: GeneratorConfig, n: int, name: str = "heldout") -> list[Scenario]:
    """``n`` maps from the same distribution as the pool, from a seed the pool never used."""
    seed = cfg.seed + VALIDATION_SEED_OFFSET
    return _with_water(cfg, random_scenarios(int(n), seed=seed, name=name, **cfg.generator_kwargs()), seed)


def curriculum_limit(pool_size: int, progress: float, start_fraction: float, ramp: float) -> int:
    """How many maps of the (easy-first) pool resets may draw from at ``progress`` in [0, 1].

    Grows linearly from ``start_fraction`` of the pool to all of it over the first ``ramp`` of
    the run; ``start_fraction = 1`` switches the curriculum off.
    """
    if not 0.0 < start_fraction <= 1.0:
        raise ConfigError(f"curriculum.start_fraction must lie in (0, 1], got {start_fraction!r}")
    if not ramp > 0.0:
        raise ConfigError(f"curriculum.ramp must be > 0, got {ramp!r}")
    t = min(1.0, max(0.0, float(progress)) / ramp)
    fraction = start_fraction + (1.0 - start_fraction) * t
    return max(1, min(pool_size, math.ceil(fraction * pool_size - 1e-9)))  # 0.6 * 100 is 60.000...01
