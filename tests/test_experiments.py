"""Every experiment of conf/experiment/ composes and its sweep expands to the runs it promises."""

from __future__ import annotations

import itertools

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from usv_torchrl.config import register_configs
from usv_torchrl.training.factories import CONF_DIR

SEEDS = {0, 1, 2}
#: experiment -> (number of runs, {(algo, scenario[, ablation])} the sweep must produce)
EXPECTED = {
    "table4": (9, {("improved_ddpg", "paper_20x20"), ("ddpg", "paper_20x20"), ("dqn", "paper_20x20")}),
    "noise_tau": (6, {("improved_ddpg", "paper_20x20"), ("improved_ddpg_paper", "paper_20x20")}),
    "obstacles": (6, {("improved_ddpg", "paper_20x20_dense"), ("improved_ddpg", "paper_triangles")}),
    "map_sizes": (6, {("improved_ddpg", "map_25x25_80"), ("improved_ddpg", "map_15x15_50")}),
    "cper": (12, {(a, s) for a in ("improved_ddpg", "cper_maddpg") for s in ("map_15x15_50", "paper_20x20")}),
    "ablations": (18, {("improved_ddpg", "paper_20x20")}),
}
#: ablation variant -> (the one field it changes, its value)
ABLATIONS = {
    "no_per": ("algo.per.alpha", 0.0),
    "no_region": ("env.k_nearest", None),
    "one_collector": ("algo.collectors", 1),
    "sparse_reward": ("env.reward", "sparse"),
    "constant_noise": ("algo.noise.schedule", "constant"),
}


@pytest.fixture(scope="module")
def hydra_conf():
    register_configs()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield lambda overrides, hydra=False: compose("config", overrides=list(overrides), return_hydra_config=hydra)
    GlobalHydra.instance().clear()


def expand(params) -> list[list[str]]:
    """The basic sweeper's cartesian product of ``hydra.sweeper.params`` (as its own parser reads it)."""
    parser = OverridesParser.create()
    axes = []
    for key, value in params.items():
        (override,) = parser.parse_overrides([f"{key}={value}"])
        if override.is_sweep_override():
            values = list(override.sweep_string_iterator())
        else:
            values = [override.get_value_element_as_str()]
        axes.append([f"{key}={v}" for v in values])
    return [list(combo) for combo in itertools.product(*axes)]


#: Single-run presets (no sweep): tested where their feature is (tests/test_generalist.py,
#: tests/test_route_guidance.py, tests/test_residual.py).
SINGLE_RUN = {"generalist", "generalist_local", "generalist_traffic", "generalist_water"}


def test_every_experiment_file_is_tested():
    assert {p.stem for p in (CONF_DIR / "experiment").glob("*.yaml")} == set(EXPECTED) | SINGLE_RUN


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_experiment_expands_to_its_runs(hydra_conf, name):
    cfg = hydra_conf([f"+experiment={name}"], hydra=True)
    params = OmegaConf.to_container(cfg.hydra.sweeper.params)
    runs = expand(params)
    n_runs, pairs = EXPECTED[name]
    assert len(runs) == n_runs
    assert len({tuple(r) for r in runs}) == n_runs  # no duplicate run
    assert f"multirun/{name}/" in cfg.hydra.sweep.dir
    assert "experiment" in cfg.hydra.job.config.override_dirname.exclude_keys
    seen, seeds = set(), set()
    for overrides in runs:
        kv = dict(o.split("=", 1) for o in overrides)
        algo = kv["algo"]
        if not (CONF_DIR / "algo" / f"{algo}.yaml").exists():
            # dqn / cper_maddpg are added by another change: check the sweep values only
            seen.add((algo, kv["scenario"]))
            seeds.add(int(kv["seed"]))
            continue
        job = hydra_conf([f"+experiment={name}", *overrides])
        assert job.algo.name == algo and job.scenario.name == kv["scenario"]
        seen.add((job.algo.name, job.scenario.name))
        seeds.add(job.seed)
    assert seen == pairs
    assert seeds == SEEDS


def test_ablation_variants_sweep_every_variant(hydra_conf):
    cfg = hydra_conf(["+experiment=ablations"], hydra=True)
    variants = {o.split("=", 1)[1] for r in expand(cfg.hydra.sweeper.params) for o in r if o.startswith("+ablation=")}
    assert variants == {"full", *ABLATIONS}
    assert {p.stem for p in (CONF_DIR / "ablation").glob("*.yaml")} == variants


def _flat(cfg) -> dict:
    out = {}

    def walk(node, prefix):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{prefix}{k}.")
        else:
            out[prefix[:-1]] = node

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    return out


@pytest.mark.parametrize("variant", sorted(ABLATIONS))
def test_each_ablation_changes_exactly_its_field(hydra_conf, variant):
    full = _flat(hydra_conf(["+experiment=ablations", "+ablation=full", "seed=0"]))
    default = _flat(hydra_conf([]))
    assert full == default  # the full method is the default improved_ddpg
    ablated = _flat(hydra_conf(["+experiment=ablations", f"+ablation={variant}", "seed=0"]))
    key, value = ABLATIONS[variant]
    changed = {k for k in full if full[k] != ablated.get(k)} - {"algo.label"}
    assert changed == {key}
    assert ablated[key] == value
    assert ablated["algo.label"] != full["algo.label"]  # so the report keeps the variants apart


def test_slurm_launcher_config_is_only_documented():
    text = (CONF_DIR / "hydra" / "launcher" / "slurm.yaml").read_text()
    assert "submitit_slurm" in text
