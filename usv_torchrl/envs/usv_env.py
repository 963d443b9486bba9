"""``USVEnv``: the paper's USV simulator as a batched TorchRL ``EnvBase``.

One instance steps ``N`` boats at once with plain batched torch: no Python loop over boats,
obstacles or sub-steps. Each boat has its own start and goal (so one batch can hold boats going
start -> goal and goal -> start, as the bidirectional search needs) and, optionally, its own map.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from usv_torchrl.envs.currents import CurrentTensors
from usv_torchrl.envs.geometry import ObstacleTensors
from usv_torchrl.envs.kinematics import KinematicLimits, integrate, wrap_angle
from usv_torchrl.envs.rewards import COLREG_REWARD_TERMS, REWARD_TERMS, RewardConfig, reward_terms
from usv_torchrl.envs.vessels import VesselTensors, advance, closest_approach, give_way_duty, swept_vessel_hits
from usv_torchrl.errors import ConfigError
from usv_torchrl.planning.route import Routes
from usv_torchrl.scenario import Scenario

DIRECTIONS = ("forward", "backward", "both")
MAP_SAMPLING = ("fixed", "per_reset")
GUIDANCE = ("none", "route")

#: Observation layout (before the obstacle block); each obstacle adds 4 features.
OBSERVATION_FIELDS = (
    "speed / max_speed",
    "angular_velocity / max_angular_velocity",
    "goal_offset_body_x / obs_scale",
    "goal_offset_body_y / obs_scale",
    "goal_distance / obs_scale",
    "cos(goal_bearing - heading)",
    "sin(goal_bearing - heading)",
    "left_edge_offset_body_x / obs_scale",
    "left_edge_offset_body_y / obs_scale",
    "right_edge_offset_body_x / obs_scale",
    "right_edge_offset_body_y / obs_scale",
    "bottom_edge_offset_body_x / obs_scale",
    "bottom_edge_offset_body_y / obs_scale",
    "top_edge_offset_body_x / obs_scale",
    "top_edge_offset_body_y / obs_scale",
)
OBSTACLE_FIELDS = ("offset_body_x / obs_scale", "offset_body_y / obs_scale", "clearance / obs_scale", "valid")
#: After the obstacle block, ``k_vessels`` vessel slots (nearest hull first), each of these 7 features.
VESSEL_FIELDS = (
    "offset_body_x / obs_scale",
    "offset_body_y / obs_scale",
    "relative_velocity_body_x / max_speed",
    "relative_velocity_body_y / max_speed",
    "cpa_clearance / obs_scale",
    "tcpa * max_speed / obs_scale",
    "valid",
)
#: Last, with ``observe_current``: the flow sensor, the current at the boat in its frame.
CURRENT_FIELDS = ("current_body_x / max_speed", "current_body_y / max_speed")


@dataclass
class USVEnvConfig:
    """Every option of ``USVEnv`` (pass them as keyword arguments), and the one place their
    defaults are written.

    Kinematics (see ``usv_torchrl.envs.kinematics``): ``dt``, ``min_speed``, ``max_speed``,
    ``max_acceleration``, ``max_angular_acceleration_deg``, ``max_angular_velocity_deg``,
    ``max_heading_change_deg``, ``steerage_speed``: the fields of ``KinematicLimits``, which
    :attr:`kinematics` builds from them.
    Reward (see ``usv_torchrl.envs.rewards``): ``reward`` in ``paper`` / ``paper_literal`` /
    ``sparse`` and the term weights: the fields of ``RewardConfig`` (``reward`` is its ``kind``),
    which :attr:`reward_config` builds from them. The two dataclasses have no defaults of their
    own, so these are the only ones; they are flat here so that the CLI keys (``env.max_speed``)
    and the ``env_options`` of checkpoints stay one flat mapping.

    The search direction is not an option: it is ``USVEnv``'s ``direction`` argument (set per
    collector by the training factory).
    """

    # kinematics
    dt: float = 1.0
    min_speed: float = 0.0
    max_speed: float = 1.0
    max_acceleration: float = 0.8
    max_angular_acceleration_deg: float = 20.0
    max_angular_velocity_deg: float = 20.0
    max_heading_change_deg: float = 30.0
    steerage_speed: float = 0.1
    # reward
    reward: str = "paper"
    goal_reward: float = 10.0
    collision_penalty: float = -5.0
    distance_weight: float = 10.0
    near_obstacle_penalty: float = -1.0
    near_obstacle_threshold: float = 1.0 / 6.0
    heading_weight: float = 5.0
    step_cost: float = -0.1
    shaping_gamma: float = 0.99
    sparse_goal_reward: float = 5.0
    sparse_collision_penalty: float = -2.0
    # COLREG terms (only on maps with vessels; 0: off; ``usv_torchrl.envs.rewards``)
    colregs_port_turn_penalty: float = 0.0
    vessel_domain_penalty: float = 0.0
    vessel_domain: float = 1.0
    # episode
    max_steps: int = 200
    initial_heading: Any = "goal"  # "goal", a world angle in degrees, or a [lo, hi] range in degrees
    initial_heading_noise_deg: float = 0.0  # uniform +- noise added to the initial heading
    map_sampling: str = "fixed"
    # observation ("dynamic region restriction")
    k_nearest: int | None = 5  # None or "all": every obstacle of the map
    sensor_range: float = math.inf  # obstacles farther than this are reported as absent
    obs_scale: float = 10.0
    padding_clearance: float = 30.0  # clearance reported for an absent obstacle slot
    # route guidance (beyond the paper): with "route" the goal features of the observation (and
    # the reward's goal terms) describe the point ``guidance_lookahead`` metres along the map's
    # planned route (``usv_torchrl.planning.route``, obstacles grown by ``guidance_margin``) and
    # the route length still to go, instead of the straight line to the goal.
    guidance: str = "none"
    guidance_lookahead: float = 1.5
    guidance_margin: float = 0.4
    # traffic and currents (beyond the paper; the defaults keep the observation as above). The
    # vessels and the current come from the scenario; these only choose what the boat observes.
    k_vessels: int = 0  # vessel slots in the observation (VESSEL_FIELDS each), nearest hull first
    observe_current: bool = False  # append the flow sensor (CURRENT_FIELDS)

    def __post_init__(self) -> None:
        if self.k_nearest == "all":
            self.k_nearest = None
        k = self.k_nearest
        if k is not None and (not isinstance(k, int) or isinstance(k, bool) or k < 0):
            raise ConfigError(f"k_nearest must be a non-negative int or None/'all', got {self.k_nearest!r}")
        kv = self.k_vessels
        if not isinstance(kv, int) or isinstance(kv, bool) or kv < 0:
            raise ConfigError(f"k_vessels must be a non-negative int, got {kv!r}")
        if not isinstance(self.observe_current, bool):
            raise ConfigError(f"observe_current must be true or false, got {self.observe_current!r}")
        if self.map_sampling not in MAP_SAMPLING:
            raise ConfigError(f"map_sampling must be one of {MAP_SAMPLING}, got {self.map_sampling!r}")
        if self.guidance not in GUIDANCE:
            raise ConfigError(f"guidance must be one of {GUIDANCE}, got {self.guidance!r}")
        if not self.guidance_lookahead > 0:
            raise ConfigError(f"guidance_lookahead must be > 0, got {self.guidance_lookahead!r}")
        if not self.guidance_margin >= 0:
            raise ConfigError(f"guidance_margin must be >= 0, got {self.guidance_margin!r}")
        if not isinstance(self.max_steps, int) or self.max_steps < 1:
            raise ConfigError(f"max_steps must be a positive int, got {self.max_steps!r}")
        for name in ("obs_scale", "padding_clearance", "sensor_range"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)!r}")
        ih = self.initial_heading
        if isinstance(ih, str):
            if ih != "goal":
                raise ConfigError(f"initial_heading must be 'goal', an angle or [lo, hi], got {ih!r}")
        elif isinstance(ih, (int, float)):
            if not math.isfinite(ih):
                raise ConfigError(f"initial_heading must be finite, got {ih!r}")
        else:
            ih = list(ih)
            if len(ih) != 2 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in ih) or ih[0] > ih[1]:
                raise ConfigError(f"initial_heading range must be [lo, hi] with lo <= hi, got {self.initial_heading!r}")
            self.initial_heading = ih
        self.kinematics  # validate
        self.reward_config

    @property
    def kinematics(self) -> KinematicLimits:
        return KinematicLimits(**{f.name: getattr(self, f.name) for f in fields(KinematicLimits)})

    @property
    def reward_config(self) -> RewardConfig:
        kw = {f.name: getattr(self, f.name) for f in fields(RewardConfig) if f.name != "kind"}
        return RewardConfig(kind=self.reward, **kw)


def _body_frame(vec: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """Rotate world vectors ``[N, ..., 2]`` into the boat frame (x forward, y to port)."""
    while cos.dim() < vec.dim() - 1:
        cos, sin = cos.unsqueeze(-1), sin.unsqueeze(-1)
    x, y = vec[..., 0], vec[..., 1]
    return torch.stack((cos * x + sin * y, -sin * x + cos * y), dim=-1)


class USVEnv(EnvBase):
    """Batched USV path-planning environment (Hua et al. 2024).

    Args:
        scenario: a ``Scenario``, or a list of them. With ``map_sampling="fixed"`` a list must
            have one map per boat (or a single map shared by all); with ``"per_reset"`` it is a
            pool from which every reset draws a map for each boat that resets.
        batch_size: ``[N]``, the number of boats.
        device: torch device.
        direction: ``"forward"`` (every boat goes start -> goal), ``"backward"`` (goal -> start) or
            ``"both"`` (even boats forward, odd ones backward).
        **options: fields of ``USVEnvConfig``.

    Observation (``[N, 15 + 4K]``, everything in the boat's frame so one policy serves both
    search directions): speed and angular velocity as fractions of their limits; goal offset,
    distance and bearing; the offset to each of the four edges of the water; then the ``K``
    nearest obstacles (``k_nearest``, "dynamic region restriction"), sorted by clearance, each as
    the offset to the nearest point of its surface (inflated by ``safety_radius``), its clearance,
    and a ``valid`` flag. Slots with no obstacle (fewer than K, or beyond ``sensor_range``) hold
    the sentinel ``(0, 0, padding_clearance / obs_scale, 0)``. See ``OBSERVATION_FIELDS``.

    With ``guidance="route"`` the five goal features describe the point ``guidance_lookahead``
    metres along the map's planned route (shortest path with obstacles grown by
    ``guidance_margin``, planned once per map at construction) and the route length still to go,
    and the reward's distance and heading terms follow them: the boat is guided along a global
    plan and the policy does the local control. The layout is unchanged.

    Vessels and currents come from the scenarios (``vessels:``, ``current:``). Every boat has its
    own copy of its map's vessels, which start over when its episode does; they move every step
    (``usv_torchrl.envs.vessels``), and a boat that comes within a vessel's radius (plus
    ``safety_radius``) at any time of the step (swept in the relative frame) collides. A current
    carries the boat (``usv_torchrl.envs.kinematics``, ``usv_torchrl.envs.currents``).
    ``k_vessels > 0`` appends that many vessel slots to the observation (``VESSEL_FIELDS``: offset
    to the vessel's centre, relative velocity over ground, clearance at the closest point of
    approach and the time to it; nearest hull first, absent slots
    ``(0, 0, 0, 0, padding_clearance / obs_scale, 0, 0)``), and ``observe_current`` the current
    at the boat (``CURRENT_FIELDS``). With maps that have vessels the output also holds
    ``vessel_position [N, V, 2]``, ``vessel_clearance`` and ``vessel_collision``. Maps without
    vessels or a current and the default options step bit for bit as before they existed.

    Episodes end when the step's segment enters the goal disk (``goal_radius``; terminated,
    ``success``; the step is cut at the entry point, where the boat stops), when the segment
    touches an obstacle or its end point leaves the water (terminated, ``collision``; checked on
    the cut segment, so a hit before the goal counts as a collision), or after ``max_steps``
    (truncated).
    """

    batch_locked = True

    def __init__(
        self,
        scenario: Scenario | Sequence[Scenario],
        batch_size: Sequence[int] | torch.Size = (1,),
        device: torch.device | str = "cpu",
        *,
        direction: str = "forward",
        **options: Any,
    ) -> None:
        batch_size = torch.Size(batch_size)
        if len(batch_size) != 1 or batch_size[0] < 1:
            raise ValueError(f"batch_size must be [N] with N >= 1, got {list(batch_size)}")
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
        super().__init__(device=device, batch_size=batch_size)
        self.config = cfg = USVEnvConfig(**options)
        self._direction_option = direction
        self.limits = cfg.kinematics
        self.reward_cfg = cfg.reward_config
        n = batch_size[0]
        scenarios = [scenario] if isinstance(scenario, Scenario) else list(scenario)
        if not scenarios:
            raise ValueError("USVEnv needs at least one scenario")
        if cfg.map_sampling == "fixed" and len(scenarios) not in (1, n):
            raise ValueError(
                f"with map_sampling='fixed' give one scenario or one per boat ({n}), got {len(scenarios)}"
            )
        self.scenarios = scenarios
        self._pool_limit = len(scenarios)  # per-reset draws use the first _pool_limit maps
        dev = self.device
        self._rng = torch.Generator(device=dev)
        self._rng.manual_seed(0)

        # Per-map tables (pool rows); boats index them through ``_map_index``.
        pool = ObstacleTensors.from_scenarios(scenarios, device=dev)
        self._pool = pool
        self._pool_size = torch.tensor([list(map(float, s.size)) for s in scenarios], device=dev)
        self._pool_start = torch.tensor([list(map(float, s.start)) for s in scenarios], device=dev)
        self._pool_goal = torch.tensor([list(map(float, s.goal)) for s in scenarios], device=dev)
        self._pool_goal_radius = torch.tensor([float(s.goal_radius) for s in scenarios], device=dev)
        self._pool_safety = torch.tensor([float(s.safety_radius) for s in scenarios], device=dev)
        # None when no map has any: the step then runs exactly the code of a map without them.
        self._vessels = VesselTensors.from_scenarios(scenarios, device=dev)
        if self._vessels.n_vessels == 0:
            self._vessels = None
        self._currents = CurrentTensors.from_scenarios(scenarios, device=dev)
        if cfg.map_sampling == "per_reset" or len(scenarios) == n and n > 1:
            self._map_index = torch.arange(n, device=dev) % len(scenarios)
            self._obstacles = pool.index_maps(self._map_index)
            self._per_boat_maps = True
        else:
            self._map_index = torch.zeros(n, dtype=torch.long, device=dev)
            self._obstacles = pool
            self._per_boat_maps = False

        if direction == "forward":
            self._direction = torch.zeros(n, dtype=torch.long, device=dev)
        elif direction == "backward":
            self._direction = torch.ones(n, dtype=torch.long, device=dev)
        else:
            self._direction = torch.arange(n, device=dev) % 2
        self._routes = None
        if cfg.guidance == "route":
            self._routes = Routes.plan(scenarios, cfg.guidance_margin).to(dev)

        m = pool.n_obstacles
        self.k = m if cfg.k_nearest is None else int(cfg.k_nearest)
        self.k_vessels = int(cfg.k_vessels)
        self.observation_dim = (
            len(OBSERVATION_FIELDS) + len(OBSTACLE_FIELDS) * self.k + len(VESSEL_FIELDS) * self.k_vessels
            + len(CURRENT_FIELDS) * cfg.observe_current
        )

        # Boat state.
        self._position = torch.zeros(n, 2, device=dev)
        self._heading = torch.zeros(n, device=dev)
        self._speed = torch.zeros(n, device=dev)
        self._angular_velocity = torch.zeros(n, device=dev)
        self._steps = torch.zeros(n, dtype=torch.long, device=dev)
        self._clearance = torch.zeros(n, m, device=dev)
        self._goal_distance = torch.zeros(n, device=dev)
        self._start = torch.zeros(n, 2, device=dev)
        self._goal = torch.zeros(n, 2, device=dev)
        v = self.n_vessels
        # each boat's row of the vessel tables, gathered when its map changes (reset, set_sim_state)
        self._vessel_tables = None if self._vessels is None else self._vessels.select(self._map_index)
        self._vessel_position = torch.zeros(n, v, 2, device=dev)
        self._vessel_heading = torch.zeros(n, v, device=dev)
        self._vessel_waypoint = torch.zeros(n, v, dtype=torch.long, device=dev)
        # Computed by _observe and read by the rest of the same step (or the next one) instead of twice:
        # the current at each boat's position (None: not computed since the state last changed
        # without an observation), and each boat's clearance to each vessel, with the rows it holds.
        self._current_here: torch.Tensor | None = None
        self._observed_vessel_clearance: tuple[torch.Tensor | None, torch.Tensor] | None = None
        self._refresh_endpoints(torch.ones(n, dtype=torch.bool, device=dev))
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        n = self.batch_size[0]
        scalar = (n, 1)

        def f():
            return Unbounded(shape=scalar, device=self.device)

        def flag():
            return Categorical(2, shape=scalar, dtype=torch.bool, device=self.device)

        self.observation_spec = Composite(
            observation=Unbounded(shape=(n, self.observation_dim), device=self.device),
            position=Unbounded(shape=(n, 2), device=self.device),
            heading=f(), speed=f(), angular_velocity=f(),
            direction=Categorical(2, shape=scalar, dtype=torch.long, device=self.device),
            success=flag(), collision=flag(),
            min_clearance=f(), heading_change=f(), forward_distance=f(),
            step_count=Unbounded(shape=scalar, dtype=torch.long, device=self.device),
            reward_terms=Composite({k: f() for k in REWARD_TERMS}, shape=(n,), device=self.device),
            shape=(n,), device=self.device,
        )
        if self._vessels is not None:
            for k in COLREG_REWARD_TERMS:
                self.observation_spec["reward_terms", k] = f()
            self.observation_spec["vessel_position"] = Unbounded(shape=(n, self.n_vessels, 2), device=self.device)
            self.observation_spec["vessel_clearance"] = f()
            self.observation_spec["vessel_collision"] = flag()
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(n, 2), device=self.device)
        self.reward_spec = Unbounded(shape=scalar, device=self.device)
        self.done_spec = Composite(
            done=flag(), terminated=flag(), truncated=flag(), shape=(n,), device=self.device
        )

    # ------------------------------------------------------------------ helpers
    @property
    def goal_radius(self) -> torch.Tensor:
        return self._pool_goal_radius[self._map_index]

    @property
    def direction(self) -> torch.Tensor:
        return self._direction

    @property
    def n_vessels(self) -> int:
        """``V``: vessel slots per boat (the most vessels of one map; 0 without any)."""
        return 0 if self._vessels is None else self._vessels.n_vessels

    def _current_at(self, p: torch.Tensor, map_index: torch.Tensor) -> torch.Tensor:
        """The current ``[n, 2]`` at ``p`` (zeros in still water)."""
        if self._currents is None:
            return torch.zeros_like(p)
        return self._currents.velocity(p, map_index)

    def _vessel_reach(self, tables: VesselTensors, map_index: torch.Tensor) -> torch.Tensor:
        """How close ``[n, V]`` a boat's centre may come to each vessel's: its radius + the safety radius."""
        return tables.radius + self._pool_safety[map_index].unsqueeze(-1)

    def _vessel_clearance(self, p, vessel_position, tables, map_index) -> torch.Tensor:
        """The clearance ``[n, V]`` of ``p`` to each hull (grown by the safety radius; padding: inf)."""
        clearance = (vessel_position - p.unsqueeze(-2)).norm(dim=-1) - self._vessel_reach(tables, map_index)
        return torch.where(tables.valid, clearance, math.inf)

    @property
    def map_index(self) -> torch.Tensor:
        """``[N]``: the index in ``scenarios`` of the map each boat is on."""
        return self._map_index

    def _refresh_endpoints(self, rows: torch.Tensor) -> None:
        """Set start/goal of boats ``rows`` (bool mask) from their map and direction."""
        idx = self._map_index
        s, g = self._pool_start[idx], self._pool_goal[idx]
        back = (self._direction == 1).unsqueeze(-1)
        start = torch.where(back, g, s)
        goal = torch.where(back, s, g)
        r = rows.unsqueeze(-1)
        self._start = torch.where(r, start, self._start)
        self._goal = torch.where(r, goal, self._goal)

    def _initial_heading(self, rows: torch.Tensor) -> torch.Tensor:
        n = rows.shape[0]
        ih = self.config.initial_heading
        if ih == "goal":
            to_goal = self._goal - self._start
            heading = torch.atan2(to_goal[:, 1], to_goal[:, 0])
        elif isinstance(ih, (int, float)):
            heading = torch.full((n,), math.radians(ih), device=self.device)
        else:
            lo, hi = math.radians(ih[0]), math.radians(ih[1])
            heading = lo + (hi - lo) * torch.rand(n, generator=self._rng, device=self.device)
        noise = self.config.initial_heading_noise_deg
        if noise:
            u = torch.rand(n, generator=self._rng, device=self.device) * 2 - 1
            heading = heading + math.radians(noise) * u
        return wrap_angle(heading)

    def _observe(self, sd: torch.Tensor, rows: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Observation ``[N, D]`` and min clearance ``[N]`` from the current state and distances.

        With ``rows`` (an index tensor), only those boats are observed (``sd`` holds their rows).
        """
        cfg = self.config
        scale = 1.0 / cfg.obs_scale
        heading, p, goal = self._heading, self._position, self._goal
        speed, omega = self._speed, self._angular_velocity
        map_index, direction = self._map_index, self._direction
        size = self._pool_size[self._map_index] if self._per_boat_maps else self._pool_size[:1]
        if rows is not None:
            heading, p, goal, speed, omega = heading[rows], p[rows], goal[rows], speed[rows], omega[rows]
            map_index, direction = map_index[rows], direction[rows]
            size = size[rows] if self._per_boat_maps else size
        cos, sin = heading.cos(), heading.sin()
        if self._routes is None:
            to_goal = goal - p
            dist = aim = to_goal.norm(dim=-1, keepdim=True)
        else:
            target, remaining = self._routes.query(p, map_index, direction, cfg.guidance_lookahead)
            to_goal = target - p
            dist, aim = remaining.unsqueeze(-1), to_goal.norm(dim=-1, keepdim=True)
        n, m = sd.shape
        # Every part is written into its columns of one preallocated output (no concatenation).
        obs = sd.new_empty((n, self.observation_dim))
        torch.div(speed, self.limits.max_speed, out=obs[:, 0])
        torch.div(omega, self.limits.max_angular_velocity, out=obs[:, 1])
        goal_body = _body_frame(to_goal, cos, sin)
        torch.mul(goal_body, scale, out=obs[:, 2:4])
        torch.mul(dist, scale, out=obs[:, 4:5])
        torch.div(goal_body, aim.clamp_min(1e-6), out=obs[:, 5:7])
        # Offsets to the four edges: (-x, 0), (W - x, 0), (0, -y), (0, H - y), rotated into the boat frame.
        # The world x axis is (cos, -sin) in the boat frame, the y axis (sin, cos).
        px, py, neg_sin = p[:, 0], p[:, 1], -sin
        left, right, bottom, top = -px, size[:, 0] - px, -py, size[:, 1] - py
        for c, (offset, axis) in enumerate(((left, cos), (left, neg_sin), (right, cos), (right, neg_sin),
                                            (bottom, sin), (bottom, cos), (top, sin), (top, cos))):
            torch.mul(offset * axis, scale, out=obs[:, 7 + c])
        min_clearance = None
        k_eff = min(self.k, m)
        col = len(OBSERVATION_FIELDS)
        if k_eff:
            sensed = sd if math.isinf(cfg.sensor_range) else torch.where(sd <= cfg.sensor_range, sd, math.inf)
            if k_eff < m:
                clear, idx = torch.topk(sensed, k_eff, dim=-1, largest=False, sorted=True)
            else:
                clear, idx = torch.sort(sensed, dim=-1)
            if math.isinf(cfg.sensor_range):
                min_clearance = clear[:, 0]
            obstacles = self._obstacles if rows is None or not self._per_boat_maps else self._obstacles.index_maps(rows)
            # Slot-major [K, N] from here on: boats innermost (see ObstacleTensors.nearest_offsets_xy).
            clear = clear.t().contiguous()
            ox, oy = obstacles.nearest_offsets_xy(p, idx.t().contiguous(), clear)
            valid = torch.isfinite(clear)
            block = obs[:, col:col + 4 * k_eff].view(n, k_eff, 4)  # [N, K, 4] view of the columns
            # where, not a product: an absent slot's offset can be NaN (inf / inf with a safety radius).
            torch.mul(torch.where(valid, cos * ox + sin * oy, 0.0), scale, out=block[..., 0].t())
            torch.mul(torch.where(valid, -sin * ox + cos * oy, 0.0), scale, out=block[..., 1].t())
            torch.mul(torch.where(valid, clear, cfg.padding_clearance), scale, out=block[..., 2].t())
            block[..., 3].t().copy_(valid)
            col += 4 * k_eff
        if self.k > k_eff:
            pad = torch.tensor([0.0, 0.0, cfg.padding_clearance * scale, 0.0], device=self.device)
            obs[:, col:col + 4 * (self.k - k_eff)] = pad.repeat(self.k - k_eff)
            col += 4 * (self.k - k_eff)
        self._observed_vessel_clearance = None
        if self.k_vessels or cfg.observe_current:
            current = self._current_at(p, map_index)
            if self._currents is not None:
                if rows is None:
                    self._current_here = current
                elif self._current_here is not None:
                    self._current_here = self._current_here.index_copy(0, rows, current)
            if self.k_vessels:
                obs[:, col:col + 7 * self.k_vessels] = self._vessel_block(p, heading, speed, current, map_index, rows)
                col += 7 * self.k_vessels
            if cfg.observe_current:
                torch.div(_body_frame(current, cos, sin), self.limits.max_speed, out=obs[:, col:col + 2])
        if min_clearance is None:
            min_clearance = sd.amin(-1) if m else torch.full((n,), math.inf, device=self.device)
        return obs, min_clearance

    def _vessel_block(self, p, heading, speed, current, map_index, rows) -> torch.Tensor:
        """The ``k_vessels`` vessel slots ``[n, 7 k_vessels]`` (see ``VESSEL_FIELDS``)."""
        cfg, kv, n = self.config, self.k_vessels, p.shape[0]
        pad = torch.tensor([0.0, 0.0, 0.0, 0.0, cfg.padding_clearance / cfg.obs_scale, 0.0, 0.0], device=self.device)
        k_eff = min(kv, self.n_vessels)
        if k_eff == 0:
            return pad.repeat(n, kv)
        q = self._vessel_position if rows is None else self._vessel_position[rows]
        course = self._vessel_heading if rows is None else self._vessel_heading[rows]
        tables = self._vessel_tables if rows is None else self._vessel_tables.select(rows)
        clearance = self._vessel_clearance(p, q, tables, map_index)
        self._observed_vessel_clearance = (rows, clearance)
        sensed = clearance if math.isinf(cfg.sensor_range) else torch.where(
            clearance <= cfg.sensor_range, clearance, math.inf)
        clear, idx = torch.topk(sensed, k_eff, dim=-1, largest=False, sorted=True)
        valid = torch.isfinite(clear)
        pick = lambda x: x.gather(1, idx.unsqueeze(-1).expand(-1, -1, 2))  # noqa: E731
        own_velocity = speed.unsqueeze(-1) * torch.stack((heading.cos(), heading.sin()), -1) + current
        offset = pick(q) - p.unsqueeze(1)
        relative_velocity = pick(tables.velocity(course)) - own_velocity.unsqueeze(1)
        dcpa, tcpa = closest_approach(offset, relative_velocity)
        reach = self._vessel_reach(tables, map_index).gather(1, idx)
        cos, sin = heading.cos(), heading.sin()
        block = torch.cat((
            _body_frame(offset, cos, sin) / cfg.obs_scale,
            _body_frame(relative_velocity, cos, sin) / self.limits.max_speed,
            ((dcpa - reach) / cfg.obs_scale).unsqueeze(-1),
            (tcpa * self.limits.max_speed / cfg.obs_scale).unsqueeze(-1),
            valid.unsqueeze(-1).to(p.dtype),
        ), dim=-1)
        block = torch.where(valid.unsqueeze(-1), block, pad.view(7))
        block = block.flatten(1)
        if kv > k_eff:
            block = torch.cat((block, pad.repeat(n, kv - k_eff)), -1)
        return block

    def _vessel_clearance_now(self, rows: torch.Tensor | None = None) -> torch.Tensor:
        """Each boat's clearance ``[n, V]`` to each vessel now (boats ``rows``, an index tensor, or all):
        what the last observation computed for these rows, else computed."""
        if self._observed_vessel_clearance is not None:
            observed_rows, clearance = self._observed_vessel_clearance
            if observed_rows is rows:
                return clearance
        if rows is None:
            return self._vessel_clearance(self._position, self._vessel_position, self._vessel_tables, self._map_index)
        return self._vessel_clearance(self._position[rows], self._vessel_position[rows],
                                      self._vessel_tables.select(rows), self._map_index[rows])

    def _traffic_output(self, vessel_collision: torch.Tensor,
                        rows: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """The vessel keys of the output (none without vessels), of boats ``rows`` (index tensor) or all."""
        if self._vessels is None:
            return {}
        position = self._vessel_position.clone() if rows is None else self._vessel_position[rows]
        return {
            "vessel_position": position,
            "vessel_clearance": self._vessel_clearance_now(rows).amin(-1).unsqueeze(-1),
            "vessel_collision": vessel_collision.unsqueeze(-1),
        }

    def _reset_vessels(self, rows: torch.Tensor) -> None:
        """Vessels of boats ``rows`` (bool mask) back to their map's starts."""
        position, heading, waypoint = self._vessel_tables.initial_state()
        r = rows.unsqueeze(-1)
        self._vessel_position = torch.where(r.unsqueeze(-1), position, self._vessel_position)
        self._vessel_heading = torch.where(r, heading, self._vessel_heading)
        self._vessel_waypoint = torch.where(r, waypoint, self._vessel_waypoint)

    def _output(self, obs, min_clearance, success, collision, heading_change, forward_distance, terms=None):
        n = self.batch_size[0]
        col = lambda x: x.unsqueeze(-1)  # noqa: E731
        out = {
            "observation": obs,
            "position": self._position.clone(),
            "heading": col(self._heading),
            "speed": col(self._speed),
            "angular_velocity": col(self._angular_velocity),
            "direction": col(self._direction),
            "success": col(success),
            "collision": col(collision),
            "min_clearance": col(min_clearance),
            "heading_change": col(heading_change),
            "forward_distance": col(forward_distance),
            "step_count": col(self._steps),
        }
        zero = torch.zeros(n, 1, device=self.device)
        names = REWARD_TERMS + (COLREG_REWARD_TERMS if self._vessels is not None else ())
        out["reward_terms"] = TensorDict(
            {k: (col(terms[k]) if terms is not None else zero) for k in names}, batch_size=(n,),
            device=self.device
        )
        return out

    # ------------------------------------------------------------------ EnvBase API
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        partial = tensordict is not None and "_reset" in tensordict.keys()
        rows = tensordict.get("_reset").reshape(n) if partial else torch.ones(n, dtype=torch.bool, device=self.device)
        false = torch.zeros(n, dtype=torch.bool, device=self.device)
        zero = torch.zeros(n, device=self.device)
        if partial:
            idx, values = self._reset_rows(rows)
            # EnvBase keeps the other rows of the output from the previous step, so those rows of
            # ``obs`` and ``min_clearance`` are never read.
            obs = torch.zeros(n, self.observation_dim, device=self.device).index_copy_(0, idx, values["observation"])
            min_clearance = zero.clone().index_copy_(0, idx, values["min_clearance"].squeeze(-1))
        else:
            self._reset_state(rows)
            sd = self._obstacles.signed_distance(self._position)
            self._clearance = sd
            obs, min_clearance = self._observe(sd)
            if self._routes is not None:  # the route length to go (obs[:, 4])
                self._goal_distance = obs[:, 4] * self.config.obs_scale
        out = self._output(obs, min_clearance, false, false, zero, zero)
        out.update(self._traffic_output(false))
        out["done"] = false.unsqueeze(-1).clone()
        out["terminated"] = false.unsqueeze(-1).clone()
        out["truncated"] = false.unsqueeze(-1).clone()
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _reset_state(self, rows: torch.Tensor) -> None:
        """Boats ``rows`` (bool mask) back to their starts (new maps first, with per-reset sampling)."""
        if self.config.map_sampling == "per_reset":
            self._resample_maps(rows)
        self._refresh_endpoints(rows)
        r2 = rows.unsqueeze(-1)
        # New tensors, not in-place writes: earlier outputs hold views of the state.
        self._position = torch.where(r2, self._start, self._position)
        self._heading = torch.where(rows, self._initial_heading(rows), self._heading)
        self._speed = torch.where(rows, 0.0, self._speed)
        self._angular_velocity = torch.where(rows, 0.0, self._angular_velocity)
        self._steps = torch.where(rows, 0, self._steps)
        if self._vessels is not None:
            self._reset_vessels(rows)
        if self._routes is None:
            self._goal_distance = (self._goal - self._position).norm(dim=-1)

    def _reset_rows(self, rows: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """Reset boats ``rows`` (bool mask, not all False): their indices and their rows of the
        reset output, ``{key: [len(idx), ...]}`` (nested keys as tuples)."""
        n = self.batch_size[0]
        self._reset_state(rows)
        idx = rows.nonzero(as_tuple=True)[0]
        if n > 1:
            # Only the reset boats need new distances and observations.
            obstacles = self._obstacles if not self._per_boat_maps else self._obstacles.index_maps(idx)
            sd_rows = obstacles.signed_distance(self._position[idx])
            self._clearance = self._clearance.index_copy(0, idx, sd_rows)
            obs_rows, min_rows = self._observe(sd_rows, rows=idx)
        else:
            sd = self._obstacles.signed_distance(self._position)
            self._clearance = sd
            obs, min_clearance = self._observe(sd)
            obs_rows, min_rows = obs[idx], min_clearance[idx]
        if self._routes is not None:  # the route length to go (obs[:, 4]; other rows: unchanged)
            self._goal_distance = self._goal_distance.index_copy(0, idx, obs_rows[:, 4] * self.config.obs_scale)
        k = idx.shape[0]
        false = torch.zeros(k, 1, dtype=torch.bool, device=self.device)
        zero = torch.zeros(k, 1, device=self.device)
        values = {
            "observation": obs_rows,
            "position": self._position[idx],
            "heading": self._heading[idx].unsqueeze(-1),
            "speed": self._speed[idx].unsqueeze(-1),
            "angular_velocity": self._angular_velocity[idx].unsqueeze(-1),
            "direction": self._direction[idx].unsqueeze(-1),
            "success": false,
            "collision": false,
            "min_clearance": min_rows.unsqueeze(-1),
            "heading_change": zero,
            "forward_distance": zero,
            "step_count": self._steps[idx].unsqueeze(-1),
            "done": false,
            "terminated": false,
            "truncated": false,
        }
        names = REWARD_TERMS + (COLREG_REWARD_TERMS if self._vessels is not None else ())
        values.update({("reward_terms", name): zero for name in names})
        if self._vessels is not None:
            # the reset boats' rows, as observed above (one boat: all rows, which are its row)
            values.update(self._traffic_output(torch.zeros(k, dtype=torch.bool, device=self.device),
                                               rows=idx if n > 1 else None))
        return idx, values

    def maybe_reset(self, tensordict: TensorDictBase) -> TensorDictBase:
        """``EnvBase.maybe_reset`` with the same result, at the cost of the done rows only.

        EnvBase resets through ``_reset`` (an output over all boats) and merges it with a
        ``where`` over every entry and every boat; here the done boats' rows of the reset output
        are written into copies of the entries (copies: the trajectory holds the old tensors). As in
        EnvBase, entries the reset does not produce (the action) are zeroed in the done rows.
        """
        n = self.batch_size[0]
        done = tensordict.get("done", None)
        leaves = dict(tensordict.items(include_nested=True, leaves_only=True))
        if (done is None or "_reset" in tensordict.keys() or tensordict.batch_size != self.batch_size
                or not all(isinstance(v, torch.Tensor) for v in leaves.values())):
            return super().maybe_reset(tensordict)
        rows = done.reshape(n)
        if not rows.any():
            return tensordict
        idx, values = self._reset_rows(rows)
        for key, old in leaves.items():
            new = old.clone()
            value = values.get(key)
            if value is None:
                new.index_fill_(0, idx, 0)
            else:
                new.index_copy_(0, idx, value.to(new.dtype))
            tensordict.set(key, new)
        for key, value in values.items():
            if key not in leaves:
                tensordict.set(key, value.new_zeros((n, *value.shape[1:])).index_copy_(0, idx, value))
        return tensordict

    @property
    def map_pool_limit(self) -> int:
        """With ``map_sampling="per_reset"``, resets draw from the first ``map_pool_limit`` maps."""
        return self._pool_limit

    def set_map_pool_limit(self, limit: int) -> None:
        """Restrict later per-reset draws to the first ``limit`` maps of the pool (a curriculum
        orders the pool from easy to hard and grows the limit as training goes on)."""
        limit = int(limit)
        if not 1 <= limit <= len(self.scenarios):
            raise ValueError(f"map pool limit must lie in [1, {len(self.scenarios)}], got {limit}")
        self._pool_limit = limit

    def _resample_maps(self, rows: torch.Tensor) -> None:
        idx = torch.nonzero(rows, as_tuple=True)[0]
        if idx.numel() == 0:
            return
        draw = torch.randint(self.map_pool_limit, (idx.numel(),), generator=self._rng, device=self.device)
        self._map_index[idx] = draw
        self._obstacles.assign_rows(idx, self._pool.index_maps(draw))
        if self._vessels is not None:
            self._vessel_tables = self._vessels.select(self._map_index)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        p0 = self._position
        goal = self._goal
        current = None
        if self._currents is not None:  # the current at p0, as the last observation computed it
            current = self._current_here if self._current_here is not None else self._currents.velocity(
                p0, self._map_index)
        boat = None  # the boat at the start of the step: what give_way vessels and the COLREG terms judge
        if self._vessels is not None:
            velocity = self._speed.unsqueeze(-1) * torch.stack((self._heading.cos(), self._heading.sin()), -1)
            boat = (p0, self._heading, velocity if current is None else velocity + current)
            duty = None  # judged only when its reward term is on (it costs a classification per vessel)
            if self.reward_cfg.colregs_port_turn_penalty:
                tables = self._vessel_tables
                duty = (give_way_duty(p0.unsqueeze(-2), self._heading.unsqueeze(-1), boat[2].unsqueeze(-2),
                                      self._vessel_position, self._vessel_heading,
                                      tables.velocity(self._vessel_heading),
                                      self._vessel_reach(tables, self._map_index)) & tables.valid).any(-1)
        (p1, heading, speed, omega, dpsi, forward) = integrate(
            self.limits, tensordict.get("action"), p0, self._heading, self._speed, self._angular_velocity, current
        )
        if current is not None:  # the distance over ground (the swept obstacle test bounds with it)
            forward = (p1 - p0).norm(dim=-1)
        # The episode ends the moment the boat enters the goal disk: cut the step there, so that
        # a boat arriving at a goal on the edge of the water (the paper's corner start, for the
        # backward search) is not counted as leaving the water after it arrived.
        reached, p1 = self._goal_entry(p0, p1, goal)
        forward = torch.where(reached, (p1 - p0).norm(dim=-1), forward)
        sd1 = self._obstacles.signed_distance(p1)
        self._position, self._heading, self._speed, self._angular_velocity = p1, heading, speed, omega
        vessel_hit = None
        if self._vessels is not None:
            q0, tables = self._vessel_position, self._vessel_tables
            self._vessel_position, self._vessel_heading, self._vessel_waypoint = advance(
                tables, q0, self._vessel_heading, self._vessel_waypoint, self.limits.dt,
                boat if tables.has_give_way else None,
            )
            reach = self._vessel_reach(tables, self._map_index)
            # A boat that reached the goal stopped there, but the sweep moves it to the goal over the
            # whole step: it may count a vessel that passes the goal later in that step (conservative).
            vessel_hit = (swept_vessel_hits(p0, p1, q0, self._vessel_position, reach) & tables.valid).any(-1)
        obs, min_clearance = self._observe(sd1)
        size = self._pool_size[self._map_index] if self._per_boat_maps else self._pool_size[:1]
        outside = (p1[:, 0] < 0) | (p1[:, 0] > size[:, 0]) | (p1[:, 1] < 0) | (p1[:, 1] > size[:, 1])
        hit = self._obstacles.swept_hits(p0, p1, self._clearance, sd1, forward, end_hit=min_clearance <= 0) | outside
        if vessel_hit is not None:
            hit = hit | vessel_hit
        reached = reached & ~hit
        self._clearance = sd1
        self._steps = self._steps + 1
        terminated = hit | reached
        truncated = (self._steps >= self.config.max_steps) & ~terminated
        # The distance the reward shapes: to the goal, or with guidance the route length to go.
        goal_distance = (goal - p1).norm(dim=-1) if self._routes is None else obs[:, 4] * self.config.obs_scale
        cos_bearing = obs[:, 5]
        colregs = {}
        if vessel_hit is not None:
            zero = torch.zeros_like(dpsi)
            clearance = torch.full_like(dpsi, math.inf)
            if self.reward_cfg.vessel_domain_penalty:
                clearance = self._vessel_clearance_now().amin(-1)
            colregs = dict(port_turn_giving_way=zero if duty is None else torch.where(duty, dpsi.clamp_min(0.0), 0.0),
                           vessel_clearance=clearance)
        terms = reward_terms(
            self.reward_cfg,
            reached=reached,
            hit=hit,
            goal_distance_before=self._goal_distance,
            goal_distance=goal_distance,
            cos_goal_bearing=cos_bearing,
            speed_fraction=speed / self.limits.max_speed,
            min_clearance=min_clearance,
            **colregs,
        )
        self._goal_distance = goal_distance
        reward = sum(terms.values())
        out = self._output(obs, min_clearance, reached, hit, dpsi, forward, terms)
        if vessel_hit is not None:
            out.update(self._traffic_output(vessel_hit))
        out["reward"] = reward.unsqueeze(-1)
        out["terminated"] = terminated.unsqueeze(-1)
        out["truncated"] = truncated.unsqueeze(-1)
        out["done"] = (terminated | truncated).unsqueeze(-1)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _goal_entry(self, p0: torch.Tensor, p1: torch.Tensor, goal: torch.Tensor):
        """Whether segment ``p0 -> p1`` enters the goal disk, and the end point cut at the entry."""
        # Component by component ([N] tensors, not [N, 2]: the same values, several times faster).
        x0, y0, x1, y1 = p0[:, 0], p0[:, 1], p1[:, 0], p1[:, 1]
        dx, dy = x1 - x0, y1 - y0
        fx, fy = x0 - goal[:, 0], y0 - goal[:, 1]
        a = (dx * dx + dy * dy).clamp_min(1e-12)
        b = 2.0 * (dx * fx + dy * fy)
        c = (fx * fx + fy * fy) - self.goal_radius**2
        disc = b * b - 4.0 * a * c
        t = (-b - disc.clamp_min(0.0).sqrt()) / (2.0 * a)
        reached = (disc >= 0) & (t <= 1.0) & ((t >= 0.0) | (c <= 0))
        t = t.clamp(0.0, 1.0)
        entry = torch.stack((torch.where(reached, x0 + t * dx, x1), torch.where(reached, y0 + t * dy, y1)), -1)
        return reached, entry

    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self._rng.manual_seed(int(seed))

    # ------------------------------------------------------------------ extras
    _SIM_STATE = (
        "_position", "_heading", "_speed", "_angular_velocity", "_steps", "_clearance",
        "_goal_distance", "_start", "_goal", "_map_index", "_direction",
    )

    _VESSEL_STATE = ("_vessel_position", "_vessel_heading", "_vessel_waypoint")

    @property
    def _state_keys(self) -> tuple[str, ...]:
        return self._SIM_STATE + (self._VESSEL_STATE if self._vessels is not None else ())

    def get_sim_state(self) -> dict[str, torch.Tensor]:
        """Every tensor of the simulation state (boats, vessels, maps, RNG), for checkpoints."""
        state = {k: getattr(self, k).clone() for k in self._state_keys}
        state["_rng"] = self._rng.get_state()
        state["_pool_limit"] = torch.tensor(self.map_pool_limit)
        return state

    def set_sim_state(self, state: dict[str, torch.Tensor]) -> None:
        """Restore a state from ``get_sim_state`` (same batch size and maps)."""
        for k in self._state_keys:
            setattr(self, k, state[k].to(self.device).clone())
        self._rng.set_state(state["_rng"])
        if "_pool_limit" in state:
            self._pool_limit = int(state["_pool_limit"])
        if self._per_boat_maps:
            self._obstacles = self._pool.index_maps(self._map_index)
        if self._vessels is not None:
            self._vessel_tables = self._vessels.select(self._map_index)
        self._current_here, self._observed_vessel_clearance = None, None  # the boats moved unobserved

    def options(self) -> dict[str, Any]:
        """The options this environment was built with, and its ``direction`` (round-trips through
        ``USVEnv(scenario, batch_size, **options)``)."""
        return {"direction": self._direction_option, **asdict(self.config)}
