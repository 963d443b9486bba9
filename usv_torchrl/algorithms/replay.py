"""Prioritized experience replay (the paper's Eq. 10-11) on TorchRL's ``TensorDictPrioritizedReplayBuffer``.

Sampling probability ``P(i) = (p_i + eps)^alpha / sum_j (p_j + eps)^alpha`` with
priority ``p_i = |delta_i|`` (written by :func:`usv_torchrl.algorithms.loss.update_step`
under the key ``"td_abs_error"``), importance weight
``w_i = (P(i) / min_j P(j))^-beta`` (so ``max w = 1``), returned in each sample as
``"priority_weight"`` next to the storage ``"index"``. New transitions get the
largest priority seen so far, so each is likely to be replayed at least once.

``alpha = 0`` reduces to uniform replay: every tree entry is ``(p + eps)^0 = 1``
and every importance weight is 1.

Usage::

    rb = build_replay_buffer(100_000, 256, alpha=0.6, beta=0.4, eps=1e-6)
    rb.extend(collector_batch.reshape(-1))   # [N_env, T] -> N_env * T transitions
    batch = rb.sample()                      # has "index" and "priority_weight"
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyMemmapStorage, LazyTensorStorage, TensorDictPrioritizedReplayBuffer
from torchrl.data.postprocs import MultiStep

__all__ = ["PRIORITY_KEY", "STEPS_KEY", "anneal_beta", "build_replay_buffer", "n_step_transitions"]

#: The key holding the per-sample priority |delta| (DDPGLoss's own "td_error" is delta^2).
PRIORITY_KEY = "td_abs_error"
#: How many env steps an n-step transition spans; TorchRL's TD(0) estimator discounts its
#: bootstrap by ``gamma ** steps_to_next_obs`` when the key is present.
STEPS_KEY = "steps_to_next_obs"


def n_step_transitions(batch: TensorDictBase, gamma: float, n_steps: int) -> TensorDictBase:
    """The ``[N, T]`` collector batch as n-step transitions (TorchRL's ``MultiStep``), terminal-safe.

    Each step ``t`` keeps its observation and action; ``("next", "reward")`` becomes
    ``sum_k gamma^k r_{t+k}`` over up to ``n_steps`` steps of the same episode, ``("next", ...)``
    the state after the last of them, and ``steps_to_next_obs`` their number (windows stop at an
    episode end and at the end of the batch, so a window may be shorter than ``n_steps``).

    ``MultiStep`` leaves the done keys of step ``t`` in place; a window that ends on a terminal
    step (a hit or the goal) would then bootstrap from the terminal state. The done keys are
    therefore gathered from the window's last step too.
    """
    if n_steps == 1:
        return batch
    done_keys = [("next", k) for k in ("done", "terminated", "truncated") if ("next", k) in batch.keys(True)]
    out = MultiStep(gamma=float(gamma), n_steps=int(n_steps))(batch)
    last = torch.arange(batch.shape[-1], device=batch.device).expand(batch.shape) + out.get(STEPS_KEY) - 1
    for key in done_keys:
        flag = batch.get(key)
        out.set(key, flag.gather(-2, last.unsqueeze(-1).expand_as(flag)) if flag.ndim > last.ndim
                else flag.gather(-1, last))
    for key in ("gamma", "nonterminal", ("next", "original_reward")):
        out.del_(key)
    return out


def build_replay_buffer(
    size: int,
    batch_size: int | None,
    alpha: float,
    beta: float,
    eps: float,
    device: torch.device | str = "cpu",
    prefetch: int | None = None,
    scratch_dir: str | None = None,
) -> TensorDictPrioritizedReplayBuffer:
    """Create the prioritized replay buffer.

    Args:
        size: capacity in transitions (oldest overwritten first).
        batch_size: default ``sample()`` size; ``None``: every ``sample(n)`` names its size.
        alpha: prioritization exponent (0: uniform).
        beta: initial importance-sampling exponent (anneal with :func:`anneal_beta`).
        eps: added to every priority so no transition has zero probability.
        device: where the stored transitions live (and so where samples come out).
        prefetch: number of batches sampled ahead in a background thread.
            Prefetched batches were drawn with the priorities of the time they
            were drawn, so priority updates act with a delay of ``prefetch``
            batches; ``None`` (default) samples synchronously.
        scratch_dir: if given, store the transitions in memory-mapped files in
            this folder (``LazyMemmapStorage``) instead of RAM / device memory.
    """
    if size <= 0 or (batch_size is not None and batch_size <= 0):
        raise ValueError(f"replay buffer size and batch_size must be > 0, got {size}, {batch_size}")
    if alpha < 0 or beta < 0 or eps < 0:
        raise ValueError(f"replay alpha, beta and eps must be >= 0, got {alpha}, {beta}, {eps}")
    if scratch_dir is not None:
        storage = LazyMemmapStorage(int(size), scratch_dir=scratch_dir, device=device)
    else:
        storage = LazyTensorStorage(int(size), device=device)
    return TensorDictPrioritizedReplayBuffer(
        alpha=float(alpha),
        beta=float(beta),
        eps=float(eps),
        storage=storage,
        priority_key=PRIORITY_KEY,
        batch_size=None if batch_size is None else int(batch_size),
        prefetch=prefetch,
    )


def anneal_beta(
    buffer: TensorDictPrioritizedReplayBuffer, beta0: float, beta_end: float, progress: float
) -> float:
    """Set the importance-sampling exponent linearly: ``beta0 + (beta_end - beta0) * clamp(progress, 0, 1)``.

    Returns the value set. (PER anneals beta towards 1 so the bias correction is
    complete by the end of training.)
    """
    progress = min(max(float(progress), 0.0), 1.0)
    beta = float(beta0) + (float(beta_end) - float(beta0)) * progress
    buffer.sampler.beta = beta
    return beta
