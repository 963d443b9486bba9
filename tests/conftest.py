"""Shared test fixtures and settings.

* Every test runs torch with one thread: small batched ops gain nothing from a second one, and on
  a loaded 2-core machine every parallel region (torch.max/min with a dim, even on 10 elements)
  can wait a scheduler time slice (~8 ms) for the other thread.
* ``TINY_RUN``: the overrides that make a training run take seconds (4 boats per collector,
  30-step episodes, 32-unit networks, 32 demonstration frames, a random warm-up and so no
  cloning term); a test adds its own run length,
  evaluation interval and logger. Import it with ``from conftest import TINY_RUN``;
  ``TINY_RUN_NO_DEMOS`` is the same for the families without ``algo.imitation`` (DQN, CPER-MADDPG).
* ``scenario_error(d, source, **kw)``: the message of the ``ScenarioError`` that
  ``Scenario.from_dict(d, source=source, **kw)`` raises, checked to start with the source.
* ``@pytest.mark.e2e``: whole training runs and CLI subprocesses; ``pytest -m "not e2e"`` is the
  fast loop.
"""

from __future__ import annotations

import pytest
import torch

TINY_RUN = (
    "env.num_envs=4", "env.steps_per_batch=4", "env.max_steps=30", "algo.warmup_frames=64", "algo.batch_size=32",
    "algo.actor_hidden=[32,32]", "algo.critic_hidden=[32,32]", "progress=false", "threads=1",
    "algo.imitation.demo_frames=32",  # the DDPG family's demonstrations (4000 by default)
    # the random warm-up above needs the labels and the cloning term off (improved DDPG's default
    # has them on: the tests of it set algo.warmup_frames=0)
    "algo.imitation.enabled=false",
)
#: ``TINY_RUN`` for the families without demonstrations (``algo=dqn``, ``algo=cper_maddpg``).
TINY_RUN_NO_DEMOS = tuple(o for o in TINY_RUN if not o.startswith("algo.imitation."))


@pytest.fixture(autouse=True)
def _one_torch_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def scenario_error(d, source: str = "maps/test.yaml", **kw) -> str:
    from usv_torchrl.scenario import Scenario, ScenarioError

    with pytest.raises(ScenarioError) as info:
        Scenario.from_dict(d, source=source, **kw)
    msg = str(info.value)
    assert msg.startswith(source + ": "), msg
    return msg
