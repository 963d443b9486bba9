"""Export the actor of a training run as a small file that ``usv_torchrl.evaluate`` loads.

    python -m usv_torchrl.export outputs/generalist/<run> models/generalist.pt [--note "how it was trained"]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from usv_torchrl.training.checkpoint import export_actor


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m usv_torchrl.export", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", help="a training checkpoint .pt or a run directory (checkpoints/last.pt)")
    parser.add_argument("out", help="where to write the actor file (e.g. models/generalist.pt)")
    parser.add_argument("--note", default=None, help="free text stored with the weights (command, minutes)")
    args = parser.parse_args(argv)
    info = {"note": args.note} if args.note else {}
    path = export_actor(args.checkpoint, args.out, **info)
    print(f"{path} ({Path(path).stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
