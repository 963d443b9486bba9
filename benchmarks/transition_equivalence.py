"""Does a speed change leave ``USVEnv``'s transitions unchanged? Compare them with another commit's.

    .venv/bin/python benchmarks/transition_equivalence.py --reference 41ecf65
    .venv/bin/python benchmarks/transition_equivalence.py --reference 41ecf65 --threads 2

Extracts commit ``--reference`` (``git archive``), runs the same seeded random-action rollouts
(``env.rollout(T, break_when_any_done=False)``, automatic partial resets) with its code and with
this tree's, each in a fresh process, and compares every entry of every transition (observation,
state, reward and its terms, done flags, vessel entries) bit for bit. The configurations cover the
code paths of the step: one shared map at N = 8192 and smaller N, K = 5 and all obstacles, both
search directions, circles / rects / polygons, a safety radius and a sensor range, per-boat and
per-reset generated maps with route guidance, vessels and a current with the COLREG terms.
Prints one line per configuration and ``IDENTICAL`` or the differing entries; exits 1 on a
difference. (``tests/test_default_transitions.py`` pins 6-boat rollouts against a recording;
this checks the large batches where vectorized and scalar loops split differently.)
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def cases():
    """``(name, scenarios, N, T, options)`` of every configuration (imports the tree on sys.path)."""
    from env_probe import generalist_maps, with_traffic

    from usv_torchrl.resources import conf_dir
    from usv_torchrl.scenario import Scenario

    def preset(name):
        return Scenario.from_yaml(conf_dir() / "scenario" / f"{name}.yaml")

    paper = preset("paper_20x20")
    pool = generalist_maps(48)
    triangles = dataclasses.replace(preset("paper_triangles"), safety_radius=0.2)
    yield "paper_k5_8192", [paper], 8192, 25, {}
    yield "paper_k5", [paper], 2048, 80, {}
    yield "paper_all_both", [paper], 1024, 60, dict(k_nearest=None, direction="both", max_steps=30)
    yield "map80_both", [preset("map_25x25_80")], 1024, 60, dict(direction="both")
    yield "triangles_safety_sensor", [triangles], 1024, 60, dict(
        k_nearest=3, sensor_range=4.0, direction="both", initial_heading=[-90.0, 90.0], initial_heading_noise_deg=10.0)
    yield "generalist", pool, 512, 60, dict(
        map_sampling="per_reset", guidance="route", k_nearest=8, direction="both", max_steps=40)
    yield "per_boat_fixed", pool[:32] * 2, 64, 60, dict(k_nearest=8)
    yield "traffic", [with_traffic(paper)], 1024, 60, dict(
        k_nearest=5, k_vessels=3, observe_current=True, colregs_port_turn_penalty=-1.0, vessel_domain_penalty=-0.5,
        direction="both")
    yield "traffic_pool", [with_traffic(s) for s in pool[:8]], 256, 60, dict(
        map_sampling="per_reset", k_nearest=8, k_vessels=2, guidance="route")
    # vessels and a current unobserved (the step computes both itself), and one boat (its own reset path)
    yield "traffic_unobserved", [with_traffic(paper)], 256, 60, dict(k_nearest=5, vessel_domain_penalty=-0.5)
    yield "traffic_one_boat", [with_traffic(paper)], 1, 200, dict(k_nearest=5, k_vessels=3, observe_current=True)


def record(root: str, out: str, threads: int) -> None:
    sys.path.insert(0, root)
    import torch

    from usv_torchrl.envs import USVEnv

    torch.set_num_threads(threads)
    data = {}
    for name, scenarios, n, steps, options in cases():
        options = dict(options)
        direction = options.pop("direction", "forward")
        env = USVEnv(scenarios if len(scenarios) > 1 else scenarios[0], batch_size=[n], direction=direction, **options)
        env.set_seed(3)
        torch.manual_seed(7)
        td = env.rollout(steps, break_when_any_done=False)
        data[name] = {".".join(k) if isinstance(k, tuple) else k: v.clone() for k, v in td.items(True, True)}
    torch.save(data, out)


def differences(want: dict, got: dict) -> list[str]:
    import torch

    bad = []
    for key in sorted(set(want) | set(got)):
        if key not in want or key not in got:
            bad.append(f"{key}: only in {'this tree' if key in got else 'the reference'}")
            continue
        w, g = want[key], got[key]
        if w.dtype != g.dtype or w.shape != g.shape:
            bad.append(f"{key}: {g.dtype}{list(g.shape)} != {w.dtype}{list(w.shape)}")
        elif not torch.equal(w.isnan(), g.isnan()) or not torch.equal(w.nan_to_num(0.0), g.nan_to_num(0.0)):
            diff = (w != g) & ~(w.isnan() & g.isnan())
            bad.append(f"{key}: {int(diff.sum())} of {w.numel()} values differ")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", metavar="REV", help="commit to compare with")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--record", nargs=2, metavar=("ROOT", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.record:
        record(*args.record, args.threads)
        return 0
    if not args.reference:
        ap.error("--reference REV is required")
    import torch

    with tempfile.TemporaryDirectory(prefix="transitions_") as tmp:
        old = Path(tmp) / "reference"
        old.mkdir()
        archive = subprocess.run(["git", "-C", str(HERE), "archive", args.reference], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive.stdout, check=True)
        files = {}
        for label, root in (("reference", old), ("this tree", HERE)):
            files[label] = Path(tmp) / f"{label.replace(' ', '_')}.pt"
            subprocess.run([sys.executable, __file__, "--threads", str(args.threads), "--record", str(root),
                            str(files[label])], check=True, cwd=root)
        want, got = (torch.load(files[k], weights_only=True) for k in ("reference", "this tree"))
    failed = False
    for name in want:
        bad = differences(want[name], got.get(name, {}))
        failed |= bool(bad)
        print(f"{name}: {'IDENTICAL' if not bad else 'DIFFERS'} ({len(want[name])} entries)")
        for line in bad:
            print(f"    {line}")
    print(f"\n{'IDENTICAL' if not failed else 'DIFFERENCES'} (reference {args.reference}, {args.threads} thread(s))")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
