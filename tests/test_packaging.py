"""Packaging: where conf/, the presets and the shipped models are found, shipped-model names, and the
gymnasium id that ``import usv_torchrl`` registers without importing torch.

The wheel itself (built, installed into a fresh venv, run from another directory) is checked by
``scripts/check_wheel.sh``, which ``.ci/run`` calls; these tests need no build.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from usv_torchrl import resources

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {"generalist", "generalist_local", "generalist_traffic", "generalist_water"}


def test_the_checkout_conf_presets_and_models_are_found():
    assert resources.conf_dir() == ROOT / "conf"
    assert all((resources.conf_dir() / f).is_file() for f in ("config.yaml", "evaluate.yaml"))
    assert resources.preset_dir() == ROOT / "conf" / "scenario"
    assert (resources.preset_dir() / "paper_20x20.yaml").is_file()
    assert resources.models_dir() == ROOT / "models"
    assert set(resources.shipped_models()) == SHIPPED
    assert resources.shipped_models()["generalist"] == ROOT / "models" / "generalist.pt"


def test_the_entry_points_read_the_resources_module():
    from usv_torchrl.envs import gym_env
    from usv_torchrl.training import factories

    assert factories.CONF_DIR == resources.conf_dir()
    assert gym_env.PRESET_DIR == resources.preset_dir()


@pytest.mark.parametrize("name", ["generalist", "generalist.pt", "models/generalist.pt"])
def test_a_shipped_model_is_found_by_name_from_any_directory(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resources.resolve_model(name) == ROOT / "models" / "generalist.pt"
    assert resources.resolve_model(Path(name)) == ROOT / "models" / "generalist.pt"


def test_an_existing_path_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "generalist.pt").write_bytes(b"mine")
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "generalist_local.pt").write_bytes(b"mine")
    (tmp_path / "generalist").mkdir()  # a run directory of that name
    for name in ("generalist.pt", "models/generalist_local.pt", "generalist"):
        assert resources.resolve_model(name) == name


@pytest.mark.parametrize("name", ["apf", "path_follower", "nope.pt", "other/generalist.pt", "generalist.yaml",
                                  "outputs/run/checkpoints/last.pt"])
def test_other_names_come_back_unchanged(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resources.resolve_model(name) == name


def test_checkpoint_loading_accepts_a_shipped_name(tmp_path, monkeypatch):
    from usv_torchrl.training.checkpoint import resolve_checkpoint

    monkeypatch.chdir(tmp_path)
    assert resolve_checkpoint("generalist_local") == ROOT / "models" / "generalist_local.pt"
    with pytest.raises(FileNotFoundError, match="no checkpoint at nope"):
        resolve_checkpoint("nope")


def test_import_usv_torchrl_registers_the_gym_id_without_torch(tmp_path):
    code = (
        "import json, sys, gymnasium, usv_torchrl\n"
        "spec = gymnasium.spec('usv_torchrl/USV-v0')\n"
        "print(json.dumps({'entry_point': spec.entry_point, 'torch': 'torch' in sys.modules,"
        " 'envs': 'usv_torchrl.envs' in sys.modules}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {
        "entry_point": "usv_torchrl.envs.gym_env:USVGymEnv", "torch": False, "envs": False,
    }


def test_registration_is_idempotent_and_matches_the_env_package():
    import gymnasium

    import usv_torchrl

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium warns when an id is registered twice
        import usv_torchrl.envs
        from usv_torchrl.envs import GYM_ID, register_gym

        register_gym()
    assert GYM_ID == usv_torchrl._GYM_ID
    assert gymnasium.spec(GYM_ID).entry_point == usv_torchrl._GYM_ENTRY_POINT
    assert gymnasium.make(GYM_ID).unwrapped.scenario.name == "paper_20x20"


def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib")
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_pyproject_ships_every_subpackage_and_every_data_folder():
    """The package list is explicit (package-dir mapping needs it): a new subpackage, or a new conf/
    group, must be added to ``[tool.setuptools] packages`` in pyproject.toml."""
    setuptools = _pyproject()["tool"]["setuptools"]
    code = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "usv_torchrl").rglob("__init__.py")}
    data = {
        ".".join(("usv_torchrl", *d.relative_to(ROOT).parts))
        for top in ("conf", "models")
        for d in [ROOT / top, *(ROOT / top).rglob("*")]
        if d.is_dir() and d.name != "__pycache__" and any(f.is_file() for f in d.iterdir())
    }
    assert set(setuptools["packages"]) == code | data
    assert setuptools["package-dir"] == {"usv_torchrl.conf": "conf", "usv_torchrl.models": "models"}


def test_package_data_globs_cover_every_conf_and_model_file():
    globs = _pyproject()["tool"]["setuptools"]["package-data"]
    for package, top in (("usv_torchrl.conf", "conf"), ("usv_torchrl.models", "models")):
        files = {p for p in (ROOT / top).rglob("*") if p.is_file() and "__pycache__" not in p.parts}
        matched = {p for g in globs[package] for p in (ROOT / top).glob(g) if p.is_file()}
        assert files and files == matched, sorted(str(p.relative_to(ROOT)) for p in files - matched)
