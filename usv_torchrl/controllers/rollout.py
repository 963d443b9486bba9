"""Rollout planner: a planner improved by simulated look-ahead (``checkpoint=vo_rollout``).

The *rollout algorithm* (Bertsekas, Tsitsiklis & Wu, "Rollout algorithms for combinatorial
optimization", J. Heuristics 3, 1997; Bertsekas, "Rollout, Policy Iteration, and Distributed
Reinforcement Learning", 2020) improves a base policy by simulating it: at every step, from the
boat's present state, candidate futures are sailed in a model over ``horizon`` steps and the
first action of the best one is taken. Our candidates are the base planner's action plus a
perturbation sequence (sampling-based model-predictive control around a base policy, as in
MPPI, Williams et al., ICRA 2016), and the search is warm-started: the chosen sequence, shifted
by one step, is the next step's first candidate, so a way out once found is kept (the model is
deterministic, so the shifted sequence sails the future it predicted).

:class:`RolloutPlanner`, batched over boats and candidates, at every step:

1. **Check.** Every boat's committed sequence (zero at the start of an episode: the base planner
   itself) is sailed in the model for ``horizon`` steps. A boat whose prediction has no collision
   keeps it (with vessels and obstacles out of the way this is the base planner, exactly).
2. **Search.** For each boat whose prediction collides, ``samples`` candidates are sailed: the
   committed sequence, zero (the base planner), constant biases held over the horizon (hard and
   half turns either way, the throttle fully back (slowing down), each turn with it, and fully
   ahead) and Gaussian sequences with standard deviations spread over ``(0, noise_std]``, half of
   them drawn every step and half held over blocks of ``block`` steps (a manoeuvre, not a
   jitter). The best becomes the committed one.
3. **Score** of a simulated future: arriving at step ``t`` scores ``1000 + horizon - t``, a
   collision at step ``t`` ``-1000 + t`` (later is better: more room to find a way out), else
   minus the route length still to go at its end; every step with a vessel closer than
   ``vessel_margin`` beyond its hull and the safety radius costs ``near_miss_cost`` (a near miss
   of the COLREG metrics is one below 1 m, ``docs/metrics.md``). With ``port_turn_cost`` every radian the boat
   turns to port while it must give way to a vessel (the env's ``colregs_port_turn`` term,
   ``usv_torchrl.envs.rewards``) costs that much, and a committed future that turns more than 5 deg
   to port so is searched too (rules 14, 15: the give-way alteration is to starboard).

**The rules' duties** (:class:`~usv_torchrl.controllers.colregs_duties.ColregsDuties`, followed
as the COLREG metrics judge them, from the env's state and then into each simulated future, where
encounters may begin too):

* ``stand_on``: a boat that must keep its course and speed (rule 17(a)(i)) sails them in the model
  (the base's ``command``) for the steps until action would be permitted, then the base; where
  that future does not collide the boat keeps them, without a search.
* ``no_port_cost``: every step, each radian beyond ``no_port_tolerance_deg`` that the simulated
  boat has turned to port of an encounter's course before its pass (rules 14, 15, 17(c); the
  metrics fail 10 deg) costs that much, and a committed future that does so is searched.
* ``pass_side_cost``: each encounter a simulated future passes on the wrong side (ahead of a
  vessel it gives way to in a crossing, starboard to starboard head-on) costs that much.

The model (:func:`predicted_scenarios`) is the env's own simulator on the same maps, with what a
planner on board could know: the boat's state, the map and its current field (a forecast) and
every vessel's position and velocity (an AIS picture), each vessel predicted to hold its course
and speed (``route`` and ``give_way`` vessels too: exact only for ``constant`` ones, which is
what the traffic and Imazu suites hold). It reads the state of the env it is built for
(``USVEnv.get_sim_state``), so it sails only that env.

Cost: ``horizon`` model steps of the base planner on ``rows`` boats for the check, and as many
for every ``rows // samples`` boats searching, per step, and one more pass where a boat must hold
(``stand_on``); on the suites 10-70 times the base planner's time (``docs/baselines.md``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.controllers.colregs_duties import ColregsDuties
from usv_torchrl.envs.colregs import Encounter
from usv_torchrl.envs.kinematics import wrap_angle
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.scenario import Scenario

__all__ = ["RolloutPlanner", "predicted_scenarios"]

#: the score of arriving / colliding (far above any distance to go on a map)
_EVENT = 1000.0


def predicted_scenarios(scenarios) -> list[Scenario]:
    """``scenarios`` with every vessel predicted at constant course and speed (the model's maps):
    behaviour ``constant``, no waypoints. The course is the vessel's state when the model starts
    from the env's, so the scenario's own one (None for a ``route`` vessel) is only a placeholder."""
    out = []
    for s in scenarios:
        vessels = tuple(dataclasses.replace(v, behaviour="constant", waypoints=(),
                                            heading_deg=v.heading_deg if v.heading_deg is not None else 0.0)
                        for v in s.vessels)
        out.append(dataclasses.replace(s, vessels=vessels))
    return out


class Future(NamedTuple):
    """What :meth:`RolloutPlanner.simulate` found of each model row's future (``[R]`` each)."""

    score: torch.Tensor
    first: torch.Tensor  #: the first action [R, 2]
    base_state: dict | None  #: a stateful base's state after its first step; None for a stateless one
    port_turn: torch.Tensor  #: radians turned to port while giving way (zero without ``port_turn_cost``)
    #: radians beyond ``no_port_tolerance_deg`` to port of an encounter's course before its pass,
    #: summed over the steps (zero without ``no_port_cost``)
    rule_port: torch.Tensor
    #: encounters passed on the wrong side (zero without ``pass_side_cost``)
    wrong_side: torch.Tensor


class RolloutPlanner(TensorDictModuleBase):
    """``base`` improved by look-ahead in a model of ``env`` (module docstring): ``"observation"``
    -> ``"action" [N, 2]`` for the ``N`` boats of ``env``.

    Args:
        env: the env the planner sails (it reads its state every step).
        base: a policy (a TensorDict module writing ``action``) for ``env``'s observation layout;
            it may read ``position``, ``heading`` and ``step_count`` too. A stateful one (the COLREG
            planner) exposes ``get_tracks()`` / ``set_tracks(tracks)`` (a dict of ``[N, ...]``
            tensors, or None), so that the simulated futures start from its state and leave it.
        horizon: the steps of every simulated future.
        samples: the candidates of a boat that searches (at least 12: the fixed ones).
        rows: the model's batch (boats x candidates sailed at once); at least ``samples`` and the
            env's ``N``.
        noise_std: the largest standard deviation of the Gaussian candidates.
        block: the steps a held Gaussian perturbation lasts.
        vessel_margin, near_miss_cost: the near-miss term of the score.
        port_turn_cost: the cost of a radian of port turn while giving way (0: none; module docstring).
        stand_on, no_port_cost, no_port_tolerance_deg, pass_side_cost: the rules' duties (module
            docstring; off by default); ``stand_on`` needs a base with ``command(observation,
            heading, speed)`` (the velocity-obstacle planners). On maps without vessels there are none.
        seed: the candidates' random generator.
        out_key: where the action goes (a demonstrator's label: ``"expert_action"``).
    """

    in_keys = ["observation"]

    #: (steer, throttle) biases held over the horizon: turns either way, slowing down, both
    BIASES = ((1.0, 0.0), (-1.0, 0.0), (0.5, 0.0), (-0.5, 0.0), (0.0, -1.0), (1.0, -1.0), (-1.0, -1.0),
              (0.5, -1.0), (-0.5, -1.0), (0.0, 1.0))

    def __init__(self, env: USVEnv, base, *, horizon: int = 20, samples: int = 32, rows: int | None = None,
                 noise_std: float = 1.0, block: int = 4, vessel_margin: float = 1.0,
                 near_miss_cost: float = 1.0, seed: int = 0, out_key: str = "action",
                 port_turn_cost: float = 0.0, stand_on: bool = False, no_port_cost: float = 0.0,
                 no_port_tolerance_deg: float = 5.0, pass_side_cost: float = 0.0) -> None:
        super().__init__()
        self.out_keys = [out_key]
        fixed = 2 + len(self.BIASES)
        for name, value, low in (("horizon", horizon, 1), ("samples", samples, fixed), ("block", block, 1)):
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
        for name, value in (("noise_std", noise_std), ("vessel_margin", vessel_margin),
                            ("near_miss_cost", near_miss_cost), ("port_turn_cost", port_turn_cost),
                            ("no_port_cost", no_port_cost), ("no_port_tolerance_deg", no_port_tolerance_deg),
                            ("pass_side_cost", pass_side_cost)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
        n = env.batch_size[0]
        rows = max(n, 2 * samples) if rows is None else rows
        if rows < max(n, samples):
            raise ValueError(f"rows must be at least the env's {n} boats and samples ({samples}), got {rows}")
        self.env, self.base = env, base
        #: what the base reads of a step (a COLREG planner: its position, heading and step count too)
        self.base_keys = ["observation", "position", "heading", "step_count"]
        self.horizon, self.samples, self.rows, self.block = horizon, samples, rows, block
        self.noise_std, self.vessel_margin, self.near_miss_cost = float(noise_std), float(vessel_margin), \
            float(near_miss_cost)
        options = env.options()
        direction = options.pop("direction")
        # per_reset: every row may be on any map (set from the env's state); the model never resets
        options["map_sampling"] = "per_reset"
        self.port_turn_cost = float(port_turn_cost)
        if self.port_turn_cost:  # the model's reward term: the heading change to port while giving way
            options["colregs_port_turn_penalty"] = -1.0
        self.model = USVEnv(predicted_scenarios(env.scenarios), batch_size=[rows], device=env.device,
                            direction=direction, **options)
        self.generator = torch.Generator(device=env.device).manual_seed(seed)
        #: each boat's committed perturbation sequence [N, horizon, 2]
        self.plan = torch.zeros(n, horizon, 2, device=env.device)
        #: boats that searched at the last step (a diagnostic)
        self.searched = torch.zeros(n, dtype=torch.bool, device=env.device)
        #: the boats' duties under the rules (None without any asked for, or on maps without vessels)
        self.duty, self.stand_on = None, bool(stand_on)
        self.no_port_cost, self.no_port_tolerance = float(no_port_cost), math.radians(no_port_tolerance_deg)
        self.pass_side_cost = float(pass_side_cost)
        if stand_on and not hasattr(base, "command"):
            raise ValueError("stand_on needs a base with command(observation, heading, speed) "
                             "(a velocity-obstacle planner)")
        if (stand_on or self.no_port_cost or pass_side_cost) and any(s.vessels for s in env.scenarios):
            self.duty = ColregsDuties(env, horizon=horizon)
        #: boats that kept a stand-on hold at the last step (a diagnostic)
        self.held = torch.zeros(n, dtype=torch.bool, device=env.device)

    def simulate(self, state: dict, observed: TensorDictBase, boats: torch.Tensor, noise: torch.Tensor,
                 hold: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None,
                 duties: dict[str, torch.Tensor] | None = None) -> Future:
        """The :class:`Future` of model rows ``r`` starting from the
        state of boat ``boats[r]`` (``state``: ``env.get_sim_state()``, ``observed``: the boats'
        input td) and sailing the base action plus ``noise[r, t]`` for ``horizon`` steps
        (``R = rows``); the base's own state is left as it was. ``hold``: ``(heading, speed, steps)``,
        each ``[R]``: row ``r`` keeps that course (world, rad) and speed for its first ``steps[r]``
        steps (the base's ``command``) instead of the base's action. ``duties``: the ``[R, V]``
        tensors of :meth:`ColregsDuties.passing` (rows ``r``), for ``no_port_cost`` and
        ``pass_side_cost``."""
        # The model is this planner's own env: its state is set row by row and it is stepped with
        # ``_step`` (no reset, no spec checks: the futures end where the horizon does).
        model, base = self.model, self.base
        # (the generator's state is the env's: the model never resets, so it draws nothing)
        model.set_sim_state({k: v if k in ("_rng", "_pool_limit") else v[boats] for k, v in state.items()})
        stateful = hasattr(base, "get_tracks")
        if stateful:
            saved = base.get_tracks()
            base.set_tracks(None if saved is None else {k: v[boats] for k, v in saved.items()})
        td = observed.select(*self.base_keys)[boats]
        scale = model.config.obs_scale
        alive = torch.ones(boats.shape[0], dtype=torch.bool, device=noise.device)
        score = torch.zeros(boats.shape[0], device=noise.device)
        first = after_first = None
        port_turn = torch.zeros(boats.shape[0], device=noise.device)
        rule_port, wrong_side = torch.zeros_like(port_turn), torch.zeros_like(port_turn)
        for t in range(self.horizon):
            action = (base(td).get("action") + noise[:, t]).clamp(-1.0, 1.0)
            if hold is not None:
                turn = wrap_angle(hold[0] - td.get("heading").reshape(-1))
                kept = base.command(td.get("observation"), turn, hold[1])
                action = torch.where((t < hold[2]).unsqueeze(-1), kept, action)
            if first is None:
                first, after_first = action, base.get_tracks() if stateful else None
            out = model._step(TensorDict({"action": action}, batch_size=[boats.shape[0]]))
            td = out.select(*self.base_keys)
            obs = out.get("observation")
            success, hit = out.get("success")[:, 0], out.get("collision")[:, 0]
            if "vessel_clearance" in out.keys():
                near = out.get("vessel_clearance")[:, 0] < self.vessel_margin
                score = score - torch.where(alive & near, self.near_miss_cost, 0.0)
            if self.port_turn_cost and "colregs_port_turn" in out.get("reward_terms").keys():
                port = -out.get(("reward_terms", "colregs_port_turn"))[:, 0]  # rad
                port_turn = port_turn + torch.where(alive, port, 0.0)
            if duties is not None:  # the rules until each encounter's pass, those begun in the future too
                heading = out.get("heading").reshape(-1)
                before = duties
                duties = self.duty.advance(duties, out.get("position"), heading, out.get("vessel_position"))
                if self.pass_side_cost:  # as the metrics judge the side: at the pass, the state before
                    passes = duties["passed"] & ~before["passed"]
                    offset = before["q"] - before["p"].unsqueeze(1)
                    ahead = (offset * before["w"]).sum(-1) <= 0.0  # the boat ahead along the vessel's course
                    # the vessel's bearing, + port
                    side = wrap_angle(torch.atan2(offset[..., 1], offset[..., 0]) - before["heading"].unsqueeze(1))
                    role = duties["role"]
                    wrong = passes & (((role == int(Encounter.CROSSING_GIVE_WAY)) & ahead)
                                      | ((role == int(Encounter.HEAD_ON)) & (side <= 0.0)))
                    wrong_side = wrong_side + torch.where(alive, wrong.sum(-1).to(wrong_side.dtype), 0.0)
                port = wrap_angle(heading.unsqueeze(1) - duties["begin_heading"])
                over = torch.where(duties["no_port"], port - self.no_port_tolerance, 0.0)
                rule_port = rule_port + torch.where(alive, over.clamp_min(0.0).amax(-1), 0.0)
            score = score + torch.where(alive & success, _EVENT + self.horizon - t, 0.0)
            score = score + torch.where(alive & hit, -_EVENT + t, 0.0)
            ended = alive & out.get("done")[:, 0]
            truncated = ended & ~success & ~hit  # the episode's step limit: scored as still going
            score = score - torch.where(truncated, obs[:, 4] * scale, 0.0)
            alive = alive & ~ended
        score = score - torch.where(alive, obs[:, 4] * scale, 0.0) - self.port_turn_cost * port_turn \
            - self.no_port_cost * rule_port - self.pass_side_cost * wrong_side
        if stateful:
            base.set_tracks(saved)
        return Future(score, first, after_first, port_turn, rule_port, wrong_side)

    def candidates(self, committed: torch.Tensor) -> torch.Tensor:
        """The ``samples`` perturbation sequences ``[B, samples, horizon, 2]`` of boats whose committed
        sequences are ``committed [B, horizon, 2]`` (module docstring, step 2)."""
        b, h, dev = committed.shape[0], self.horizon, committed.device
        bias = torch.tensor(self.BIASES, device=dev).view(1, -1, 1, 2).expand(b, -1, h, 2)
        n_random = self.samples - 2 - len(self.BIASES)
        std = torch.linspace(self.noise_std / max(n_random, 1), self.noise_std, n_random, device=dev)
        white = torch.randn(b, n_random, h, 2, generator=self.generator, device=dev)
        blocks = torch.randn(b, n_random, -(-h // self.block), 2, generator=self.generator, device=dev)
        held = blocks.repeat_interleave(self.block, dim=2)[:, :, :h]
        # even candidates white, odd ones held, each at its own standard deviation
        kind = (torch.arange(n_random, device=dev) % 2 == 0).view(1, -1, 1, 1)
        random = torch.where(kind, white, held) * std.view(1, -1, 1, 1)
        return torch.cat((committed.unsqueeze(1), torch.zeros_like(committed).unsqueeze(1), bias, random), 1)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        env, n = self.env, self.env.batch_size[0]
        state = env.get_sim_state()
        self.plan = torch.where((state["_steps"] == 0).view(-1, 1, 1), 0.0, self.plan)  # a new episode
        everyone = torch.arange(self.rows, device=self.plan.device) % n  # row r checks boat r mod N
        duties = None
        if self.duty is not None:
            self.duty.update(state)
            if self.no_port_cost or self.pass_side_cost:
                duties = self.duty.passing()

        def rows_of(boats):  # the duties of the model rows' boats
            return None if duties is None else {k: v[boats] for k, v in duties.items()}

        keep, kept_action = self._hold(state, tensordict, everyone, rows_of(everyone))
        check = self.simulate(state, tensordict, everyone, self.plan[everyone], duties=rows_of(everyone))
        action = torch.where(keep.unsqueeze(-1), kept_action, check.first[:n])
        # a hold kept: the base after it, and no search
        plan = torch.where(keep.view(-1, 1, 1), 0.0, self.plan)
        risky = check.score[:n] < -_EVENT / 2
        if self.port_turn_cost:
            risky = risky | (check.port_turn[:n] > math.radians(5.0))
        if self.no_port_cost:
            risky = risky | (check.rule_port[:n] > 0.0)
        searching = torch.nonzero(risky & ~keep, as_tuple=True)[0]
        self.searched = torch.zeros(n, dtype=torch.bool, device=self.plan.device)
        self.searched[searching] = True
        per_pass = self.rows // self.samples
        for chunk in searching.split(per_pass) if searching.numel() else ():  # boats with all their candidates
            noise = self.candidates(plan[chunk])  # [b, S, H, 2]
            boats = chunk.repeat_interleave(self.samples)
            pad = self.rows - boats.shape[0]  # the model's batch is fixed: fill it with copies
            flat = noise.flatten(0, 1)
            boats = torch.cat((boats, boats[:1].expand(pad)))
            flat = torch.cat((flat, flat[:1].expand(pad, -1, -1)))
            future = self.simulate(state, tensordict, boats, flat, duties=rows_of(boats))
            best = future.score[: chunk.shape[0] * self.samples].view(-1, self.samples).argmax(-1)  # [b]
            pick = torch.arange(chunk.shape[0], device=best.device) * self.samples + best
            action[chunk] = future.first[pick]
            plan = plan.index_copy(0, chunk, noise[torch.arange(chunk.shape[0]), best])
        # the chosen sequences, one step on; a stateful base as its first step of the check left it
        # (the same for every candidate: the perturbation is added after it)
        self.plan = torch.cat((plan[:, 1:], torch.zeros_like(plan[:, :1])), 1)
        if check.base_state is not None:
            self.base.set_tracks({k: v[:n] for k, v in check.base_state.items()})
        tensordict.set(self.out_keys[0], action)
        return tensordict

    def _hold(self, state: dict, observed: TensorDictBase, everyone: torch.Tensor,
              duties) -> tuple[torch.Tensor, torch.Tensor]:
        """``(keep [N], action [N, 2])``: the boats that keep a stand-on hold, and its first action.
        Each boat that must keep its course and speed (``stand_on``; :class:`ColregsDuties`) sails
        them in the model for the steps the duty lasts, then the base; where that future does not
        collide, the hold is kept. ``everyone``: the model rows' boats (of the check)."""
        n = self.env.batch_size[0]
        self.held = torch.zeros(n, dtype=torch.bool, device=self.plan.device)
        none = (self.held, torch.zeros(n, 2, device=self.plan.device))
        if not self.stand_on or self.duty is None:
            return none
        required, heading, speed, steps = self.duty.hold()
        if not bool(required.any()):
            return none
        hold = (heading[everyone], speed[everyone], steps[everyone])
        future = self.simulate(state, observed, everyone, torch.zeros_like(self.plan[everyone]), hold=hold,
                               duties=duties)
        self.held = required & (future.score[:n] > -_EVENT / 2)
        return self.held, future.first[:n]
