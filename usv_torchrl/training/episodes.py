"""Per-episode bookkeeping over collector batches: one row per finished boat trajectory."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from usv_torchrl.envs.rewards import REWARD_TERMS

DIRECTION_NAMES = ("forward", "backward")


class EpisodeTracker:
    """Accumulates return and reward terms of ``N`` boats across ``[N, T]`` batches.

    Episodes span batches (the collector resets boats as they finish), so the running sums
    live here. The loop runs over the T steps of a batch, vectorized over boats.
    """

    def __init__(self, num_envs: int, device: torch.device | str = "cpu") -> None:
        self.returns = torch.zeros(num_envs, device=device)
        self.terms = torch.zeros(num_envs, len(REWARD_TERMS), device=device)

    def update(self, batch: TensorDictBase) -> list[dict]:
        """Rows (``direction``, ``return``, ``steps``, ``success``, ``collision``, ``term_*``) of
        the episodes that finished in ``batch``, in the order they finished."""
        nxt = batch.get("next")
        reward = nxt.get("reward")[..., 0]  # [N, T]
        done = nxt.get("done")[..., 0]
        terms = torch.stack([nxt.get(("reward_terms", k))[..., 0] for k in REWARD_TERMS], -1)  # [N, T, K]
        success = nxt.get("success")[..., 0]
        collision = nxt.get("collision")[..., 0]
        steps = nxt.get("step_count")[..., 0]
        direction = batch.get("direction")[..., 0]
        rows = []
        for t in range(reward.shape[1]):
            self.returns += reward[:, t]
            self.terms += terms[:, t]
            finished = done[:, t].nonzero(as_tuple=True)[0]
            for i in finished.tolist():
                row = {
                    "direction": DIRECTION_NAMES[int(direction[i, t])],
                    "return": float(self.returns[i]),
                    "steps": int(steps[i, t]),
                    "success": bool(success[i, t]),
                    "collision": bool(collision[i, t]),
                }
                row.update({f"term_{k}": float(self.terms[i, j]) for j, k in enumerate(REWARD_TERMS)})
                rows.append(row)
            if finished.numel():
                self.returns[finished] = 0.0
                self.terms[finished] = 0.0
        return rows

    def state_dict(self) -> dict:
        return {"returns": self.returns.clone(), "terms": self.terms.clone()}

    def load_state_dict(self, state: dict) -> None:
        self.returns.copy_(state["returns"])
        self.terms.copy_(state["terms"])
