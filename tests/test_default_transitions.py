"""Maps without vessels or a current step exactly as before vessels and currents existed.

``tests/data/default_transitions.pt`` holds rollouts recorded at commit 5a42f21 (the base of the
vessels work, before any of it) by ``python tests/test_default_transitions.py --record``, on CPU
with one torch thread. The test replays the same rollouts and compares every
key of every transition (observation, state, reward and its terms, done flags), with automatic
partial resets, both search directions, per-reset map sampling and route guidance. The new options
left at their defaults and set to their defaults explicitly must give the same bits.

Integer and boolean entries (done flags, outcomes) must be equal; floats within 1e-5. On the
recording machine (2-core Intel Xeon VM, torch 2.14.1) they were bit-identical when the vessels work
landed; the tolerance only keeps the test meaningful on CPUs whose vectorized sin / cos round
differently in the last bits. To record again from the base code, e.g. in a scratch worktree:
``git worktree add /tmp/base 5a42f21 && cp tests/test_default_transitions.py /tmp/base/tests/ &&
(cd /tmp/base && PYTHONPATH=. python tests/test_default_transitions.py --record)`` and copy
``/tmp/base/tests/data/default_transitions.pt`` here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from usv_torchrl.envs import USVEnv
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Scenario

RECORDING = Path(__file__).parent / "data" / "default_transitions.pt"
STEPS = 60


def _maps() -> dict[str, Scenario]:
    return {name: Scenario.from_yaml(conf_dir() / "scenario" / f"{name}.yaml")
            for name in ("paper_20x20", "open_20x20", "paper_triangles")}


def _cases(maps: dict[str, Scenario]) -> dict[str, tuple[list[Scenario], dict]]:
    return {
        "paper_both": ([maps["paper_20x20"]], dict(direction="both", max_steps=25)),
        "pool_route": (
            list(maps.values()),
            dict(direction="both", max_steps=30, map_sampling="per_reset", guidance="route",
                 initial_heading=[-90.0, 90.0], initial_heading_noise_deg=10.0, k_nearest=3),
        ),
        # steered at the goal, so that boats arrive (the goal-entry cut) and reset
        "open_seek": ([maps["open_20x20"]], dict(direction="both", max_steps=60, seek=True)),
    }


def rollout(scenarios: list[Scenario], options: dict) -> dict[str, torch.Tensor]:
    """A seeded random-action rollout of 6 boats, flattened to ``{key: tensor}``."""
    options = dict(options)
    direction, seek = options.pop("direction"), options.pop("seek", False)
    env = USVEnv(scenarios, batch_size=[6], direction=direction, **options)
    env.set_seed(3)
    actions = torch.rand(STEPS, 6, 2, generator=torch.Generator().manual_seed(7)) * 2 - 1
    it = iter(actions)

    def policy(td):
        action = next(it)
        if seek:  # steer by the sine of the goal bearing (observation[:, 6]), full ahead
            action = torch.stack((3.0 * td["observation"][:, 6], torch.ones(6)), -1).clamp(-1, 1)
        return td.set("action", action)

    td = env.rollout(STEPS, policy=policy, break_when_any_done=False)
    return {".".join(k) if isinstance(k, tuple) else k: v.clone()
            for k, v in td.items(include_nested=True, leaves_only=True)}


def record() -> None:
    torch.set_num_threads(1)
    maps = _maps()
    data = {name: rollout(s, o) for name, (s, o) in _cases(maps).items()}
    RECORDING.parent.mkdir(exist_ok=True)
    torch.save(data, RECORDING)
    print(f"wrote {RECORDING}: {', '.join(f'{k} ({len(v)} keys)' for k, v in data.items())}")


def _assert_same(name: str, got: dict, want: dict) -> None:
    assert sorted(got) == sorted(want), f"{name}: keys differ: {sorted(set(got) ^ set(want))}"
    for key, w in want.items():
        g = got[key]
        what = f"{name}.{key}: {g.dtype}{list(g.shape)} != {w.dtype}{list(w.shape)}"
        assert g.dtype == w.dtype and g.shape == w.shape, what
        if g.is_floating_point():
            torch.testing.assert_close(g, w, rtol=0, atol=1e-5, msg=lambda m: f"{name}.{key}: {m}")
        else:
            assert torch.equal(g, w), f"{name}.{key}: differs"


def test_default_rollouts_match_the_recording():
    want = torch.load(RECORDING, weights_only=True)
    maps = _maps()
    for name, (scenarios, options) in _cases(maps).items():
        _assert_same(name, rollout(scenarios, options), want[name])


def test_the_new_options_at_their_defaults_and_empty_traffic_keys_change_nothing():
    want = torch.load(RECORDING, weights_only=True)
    maps = {name: Scenario.from_dict({**s.to_dict(), "vessels": [], "current": None}, source=name)
            for name, s in _maps().items()}
    for name, (scenarios, options) in _cases(maps).items():
        _assert_same(name, rollout(scenarios, {**options, "k_vessels": 0, "observe_current": False}), want[name])


if __name__ == "__main__" and "--record" in sys.argv:
    record()
