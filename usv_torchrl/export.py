"""Export the actor of a training run as a small file that ``usv_torchrl.evaluate`` loads.

    python -m usv_torchrl.export outputs/generalist/<run> models/generalist.pt [--note "how it was trained"]

The file is written in the current checkpoint format (safe to load, with a header). A training
checkpoint of an older release is refused as unsafe to load unless ``--trust-checkpoint`` is
given; exporting it with that option is also how to turn it into a file that loads safely.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from usv_torchrl.cli import exit_on_user_error
from usv_torchrl.errors import UserError
from usv_torchrl.training.checkpoint import export_actor, trusting_checkpoints

#: How the entry point names itself in its one-line errors.
PROG = "usv_torchrl.export"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m usv_torchrl.export", description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint",
                        help="a training checkpoint .pt or a run directory (checkpoints/last.pt)")
    parser.add_argument("out", help="where to write the actor file (e.g. models/generalist.pt)")
    parser.add_argument("--note", default=None, help="free text stored with the weights (command, minutes)")
    parser.add_argument("--trust-checkpoint", action="store_true",
                        help="load a checkpoint that the safe loader refuses (older releases' training "
                             "checkpoints); its pickle can run any code, so only for files you trust")
    args = parser.parse_args(argv)
    info = {"note": args.note} if args.note else {}
    with exit_on_user_error(PROG), trusting_checkpoints(args.trust_checkpoint):
        try:
            path = export_actor(args.checkpoint, args.out, **info)
        except UserError:
            raise
        except OSError as err:  # writing the output (problems reading the input are CheckpointErrors)
            where = f"{err.filename}: " if err.filename not in (None, args.out) else ""
            raise UserError(f"{args.out}: cannot write ({where}{err.strerror or err})") from err
    print(f"{path} ({Path(path).stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
