#!/usr/bin/env bash
# Build the usv-torchrl wheel, install it into a fresh venv outside the checkout, and run the
# entry points from another directory: the gymnasium id, the scenario CLI on the installed presets,
# one tiny training, one evaluation of a shipped model. Proves that conf/ and models/ ship inside
# the wheel (usv_torchrl/conf, usv_torchrl/models) and that nothing reads the checkout.
#
#   bash scripts/check_wheel.sh          # from anywhere; KEEP=1 keeps the temporary folder
#
# The wheel installs with --no-deps; its dependencies are linked (symlinks, no copy) from the
# project's .venv, which `scripts/setup.sh` resolved from the same pyproject.toml, and `pip check`
# then proves every requirement the wheel declares is met. A second full torch install (about 6 GB)
# once filled a CI machine's disk. FULL=1 installs the dependencies from the index instead (network;
# about 1-2 minutes when pip's cache holds them); so does a checkout without .venv.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3

TMP="$(mktemp -d "${TMPDIR:-/tmp}/usv-wheel.XXXXXX")"
if [ "${KEEP:-0}" = 1 ]; then echo "check_wheel: keeping $TMP"; else trap 'rm -rf "$TMP"' EXIT; fi
SRC="$TMP/src" DIST="$TMP/dist" VENV="$TMP/venv" WORK="$TMP/work"
mkdir -p "$SRC" "$DIST" "$WORK"
t0=$SECONDS
step() { echo "check_wheel: [$((SECONDS - t0)) s] $*"; }

# 1. Build from a copy of what git would ship (tracked + untracked-but-not-ignored files), so a
#    stale build/ or egg-info in the checkout cannot leak into the wheel, and nothing is written there.
step "copying the source tree"
if git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    git -C "$ROOT" ls-files -z --cached --others --exclude-standard \
        | while IFS= read -r -d '' f; do if [ -e "$f" ]; then printf '%s\0' "$f"; fi; done \
        | tar --null -T - -cf - | tar -xf - -C "$SRC"
else
    tar --exclude=./.venv --exclude=./build --exclude='*.egg-info' --exclude=./outputs --exclude=./multirun \
        -cf - . | tar -xf - -C "$SRC"
fi
step "building the wheel (pip wheel, as pip install . does)"
"$PY" -m venv "$VENV"
quiet() { "$@" > "$TMP/log" 2>&1 || { cat "$TMP/log"; echo "check_wheel: failed: $*" >&2; exit 1; }; }
quiet "$VENV/bin/python" -m pip wheel --no-deps -w "$DIST" "$SRC"
WHEEL="$(ls "$DIST"/usv_torchrl-*.whl)"
"$PY" - "$WHEEL" <<'EOF'
import sys, zipfile
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
need = ["usv_torchrl/conf/config.yaml", "usv_torchrl/conf/evaluate.yaml", "usv_torchrl/conf/scenario/paper_20x20.yaml",
        "usv_torchrl/models/generalist.pt", "usv_torchrl/models/generalist_local.pt",
        "usv_torchrl/models/generalist_traffic.pt", "usv_torchrl/models/generalist_water.pt",
        "usv_torchrl/resources.py"]
missing = [n for n in need if n not in names]
assert not missing, f"wheel lacks {missing}"
print(f"check_wheel: {sys.argv[1].rsplit('/', 1)[-1]}: {len(names)} files, conf/ and models/ inside")
EOF

# 2. A fresh venv with the wheel and its dependencies: linked from the project's venv (skipping
#    its editable usv_torchrl and pip; setuptools too, whose version torch pins), or installed.
purelib() { "$1" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])'; }
DEPS="$( [ -x "$ROOT/.venv/bin/python" ] && purelib "$ROOT/.venv/bin/python" || true)"
SITE="$(purelib "$VENV/bin/python")"
if [ "${FULL:-0}" != 1 ] && [ -n "$DEPS" ] && [ -d "$DEPS/torch" ]; then
    step "installing the wheel (--no-deps) into the fresh venv, dependencies linked from $DEPS"
    rm -rf "$SITE"/setuptools "$SITE"/setuptools-* "$SITE"/pkg_resources "$SITE"/_distutils_hack "$SITE"/distutils-precedence.pth
    for entry in "$DEPS"/*; do
        name="$(basename "$entry")"
        case "$name" in
            usv_torchrl*|__editable__*|_usv_torchrl*|pip|pip-*|__pycache__) continue;;
        esac
        [ -e "$SITE/$name" ] || ln -s "$entry" "$SITE/$name"
    done
    quiet "$VENV/bin/python" -m pip install --no-deps "$WHEEL"
    quiet "$VENV/bin/python" -m pip check
    echo "check_wheel: pip check: the wheel's requirements are met"
else
    step "installing the wheel and its dependencies from the index into the fresh venv"
    quiet "$VENV/bin/python" -m pip install "$WHEEL"
fi

# 3. The entry points, from a directory outside the checkout, with no path back into it.
cd "$WORK"
unset PYTHONPATH
export CI=true OMP_NUM_THREADS=1 MPLBACKEND=Agg
P="$VENV/bin/python"

step "import usv_torchrl registers the gymnasium id (without torch)"
"$P" - "$VENV" <<'EOF'
import sys

import gymnasium

import usv_torchrl

assert usv_torchrl.__file__.startswith(sys.argv[1]), f"imported {usv_torchrl.__file__}, not the installed wheel"
assert "torch" not in sys.modules, "import usv_torchrl imported torch"
env = gymnasium.make("usv_torchrl/USV-v0")  # default scenario: the installed preset paper_20x20
obs, _ = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
print(f"check_wheel: gymnasium.make('usv_torchrl/USV-v0') ok, observation {obs.shape}")
EOF
PRESETS="$("$P" -c 'from usv_torchrl.resources import preset_dir; print(preset_dir())')"
case "$PRESETS" in "$VENV"/*) ;; *) echo "check_wheel: presets found at $PRESETS, not in the wheel" >&2; exit 1;; esac

step "usv-scenario check on the installed presets"
"$VENV/bin/usv-scenario" check "$PRESETS"/paper_20x20.yaml "$PRESETS"/open_20x20.yaml

step "python -m usv_torchrl.train (tiny)"
"$P" -m usv_torchrl.train episodes=4 env.num_envs=4 env.steps_per_batch=4 env.max_steps=30 \
    algo.imitation.demo_frames=64 algo.batch_size=32 "algo.actor_hidden=[32,32]" "algo.critic_hidden=[32,32]" \
    progress=false threads=1 logger=csv run_dir="$WORK/run" hydra.run.dir="$WORK/hydra_train" \
    > "$WORK/train.out"
"$P" - "$WORK/train.out" "$WORK/run" <<'EOF'
import json, pathlib, sys
m = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert m["episodes"] >= 4 and m["frames"] > 0, m
assert (pathlib.Path(sys.argv[2]) / "checkpoints" / "last.pt").is_file()
print(f"check_wheel: train ok: {m['episodes']} episodes, {m['frames']} frames, {m['updates']} updates, "
      f"final evaluation mode={m['mode']}")
EOF

step "python -m usv_torchrl.evaluate checkpoint=generalist (the shipped model, by name) on a preset"
"$P" -m usv_torchrl.evaluate checkpoint=generalist scenario_file="$PRESETS/paper_20x20.yaml" \
    out_dir="$WORK/eval" hydra.run.dir="$WORK/hydra_eval" > "$WORK/eval.out"
"$P" - "$WORK/eval.out" <<'EOF'
import json, sys
m = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
assert m["algo"] == "generalist_route", m
print(f"check_wheel: evaluate ok: success={m['success']} path_ratio={m['path_ratio']}")
EOF

step "done: the installed wheel works outside the checkout"
