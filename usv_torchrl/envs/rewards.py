"""Reward functions: the paper's continuous reward, its literal form, and the sparse baseline.

Each function returns the named terms (``REWARD_TERMS``) as ``[N]`` tensors; the reward is their
sum. All three share one signature so the environment picks one by name.

``paper_literal`` is Table 1 / Eq. 9 of Hua et al. (2024) as printed:

    +10 at the goal, -5 on a hit, 10 exp(-d), -1 within the near-obstacle threshold, 5 cos(theta)

Taken literally it pays more for stalling than for arriving: a boat standing still, pointed at
the goal, earns 5 per step (1000 over 200 steps) against about 160 for driving straight there,
and DDPG learns to stall. ``paper`` (the default) keeps every term of the paper and its weights
but makes the two dense terms impossible to farm:

- heading: ``5 cos(theta) * v / v_max``. Since the distance to the goal changes at
  ``dd/dt = -v cos(theta)``, summed over an episode this is (up to discretisation) 5 x the
  distance gained: it pays for progress, not for pointing.
- distance: the potential difference ``gamma * Phi(s') - Phi(s)`` with the paper's
  ``Phi = 10 exp(-d)``: potential-based shaping (Ng et al., 1999) that keeps the optimal policy
  and pays nothing for staying put.
- step cost: a small ``-0.1`` per step, so that time spent is never free.

``sparse`` is the paper's Eq. 4 baseline: -2 on a hit, +5 on arrival, 0 otherwise.

COLREG terms (``COLREG_REWARD_TERMS``, beyond the paper; any reward kind; only on maps with
vessels, where the env passes their inputs; weights 0 by default, so they change nothing unless
asked for):

- ``colregs_port_turn``: ``colregs_port_turn_penalty`` per radian of heading change to port
  (counter-clockwise) in a step that began with a give-way duty (a rule 15 crossing with the
  vessel on the boat's starboard side, or a rule 14 head-on, with a risk of collision:
  ``usv_torchrl.envs.vessels.give_way_duty``), where the rules ask for an alteration to starboard;
- ``vessel_domain``: ``vessel_domain_penalty`` per step that ends with a vessel's hull closer than
  ``vessel_domain`` (m) to the boat's centre beyond the safety radius (the COLREG metrics' near
  miss, ``docs/metrics.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from usv_torchrl.errors import ConfigError

REWARD_TERMS = ("goal", "collision", "distance", "near_obstacle", "heading", "step_cost")
#: The terms added on maps with vessels (``reward_terms`` holds them only there).
COLREG_REWARD_TERMS = ("colregs_port_turn", "vessel_domain")
REWARDS = ("paper", "paper_literal", "sparse")


@dataclass(frozen=True)
class RewardConfig:
    """The reward (``kind``: one of ``REWARDS``) and the weights of its terms, validated.

    Every field is an option of the environment: the values and their defaults (the paper's) are
    written once, in ``USVEnvConfig`` (``kind`` is its ``reward``), and
    ``USVEnvConfig(...).reward_config`` builds this object from them.
    """

    kind: str
    goal_reward: float
    collision_penalty: float
    distance_weight: float
    near_obstacle_penalty: float
    near_obstacle_threshold: float
    heading_weight: float
    step_cost: float
    shaping_gamma: float
    sparse_goal_reward: float
    sparse_collision_penalty: float
    colregs_port_turn_penalty: float
    vessel_domain_penalty: float
    vessel_domain: float

    def __post_init__(self) -> None:
        if self.kind not in REWARDS:
            raise ConfigError(f"reward must be one of {REWARDS}, got {self.kind!r}")
        if not 0.0 < self.shaping_gamma <= 1.0:
            raise ConfigError(f"shaping_gamma must lie in (0, 1], got {self.shaping_gamma!r}")
        if self.near_obstacle_threshold < 0:
            raise ConfigError(f"near_obstacle_threshold must be >= 0, got {self.near_obstacle_threshold!r}")
        if not self.vessel_domain >= 0:
            raise ConfigError(f"vessel_domain must be >= 0, got {self.vessel_domain!r}")


def reward_terms(
    cfg: RewardConfig,
    *,
    reached: torch.Tensor,
    hit: torch.Tensor,
    goal_distance_before: torch.Tensor,
    goal_distance: torch.Tensor,
    cos_goal_bearing: torch.Tensor,
    speed_fraction: torch.Tensor,
    min_clearance: torch.Tensor,
    port_turn_giving_way: torch.Tensor | None = None,
    vessel_clearance: torch.Tensor | None = None,
) -> dict[str, torch.Tensor]:
    """The named reward terms for one step of every boat (all inputs and outputs ``[N]``).

    With ``port_turn_giving_way`` (the step's heading change to port, rad, where it began with a
    give-way duty, else 0) and ``vessel_clearance`` (the least hull clearance to a vessel after
    the step), the ``COLREG_REWARD_TERMS`` follow the others."""
    terms = _terms(cfg, reached, hit, goal_distance_before, goal_distance, cos_goal_bearing, speed_fraction,
                   min_clearance)
    if port_turn_giving_way is not None:
        terms["colregs_port_turn"] = cfg.colregs_port_turn_penalty * port_turn_giving_way
        terms["vessel_domain"] = cfg.vessel_domain_penalty * (vessel_clearance < cfg.vessel_domain).to(
            port_turn_giving_way.dtype)
    return terms


def _terms(cfg, reached, hit, goal_distance_before, goal_distance, cos_goal_bearing, speed_fraction, min_clearance):
    zero = torch.zeros_like(goal_distance)
    reached_f, hit_f = reached.to(zero.dtype), hit.to(zero.dtype)
    if cfg.kind == "sparse":
        return {
            "goal": cfg.sparse_goal_reward * reached_f,
            "collision": cfg.sparse_collision_penalty * hit_f,
            "distance": zero,
            "near_obstacle": zero,
            "heading": zero,
            "step_cost": zero,
        }
    near = (min_clearance < cfg.near_obstacle_threshold).to(zero.dtype)
    terms = {
        "goal": cfg.goal_reward * reached_f,
        "collision": cfg.collision_penalty * hit_f,
        "near_obstacle": cfg.near_obstacle_penalty * near,
    }
    if cfg.kind == "paper_literal":
        terms["distance"] = cfg.distance_weight * torch.exp(-goal_distance)
        terms["heading"] = cfg.heading_weight * cos_goal_bearing
        terms["step_cost"] = zero
    else:  # paper
        phi_before = cfg.distance_weight * torch.exp(-goal_distance_before)
        phi_after = cfg.distance_weight * torch.exp(-goal_distance)
        terms["distance"] = cfg.shaping_gamma * phi_after - phi_before
        terms["heading"] = cfg.heading_weight * cos_goal_bearing * speed_fraction
        terms["step_cost"] = torch.full_like(zero, cfg.step_cost)
    return {k: terms[k] for k in REWARD_TERMS}
