"""The package's imports point one way: down the layers of ``LAYERS`` (docs/ARCHITECTURE.md, "Layers").

Every ``usv_torchrl`` module belongs to one layer, and may import its own layer and those below,
never one above: not at the top of a file, and not inside a function either (an import inside a
function still runs, it only runs later). Imports inside functions are kept only where they keep
start-up light (matplotlib, hydra, tqdm, torch for a tool that does not need it), and each says so
with a ``# lazy: <why>`` comment on its line.

The imports are read with ``ast`` from the source, so nothing is imported to check them.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO / "usv_torchrl"
ROOT = "usv_torchrl"

#: The layers, lowest first. A module belongs to the entry that names it or its package; the longest
#: name wins (``usv_torchrl.scenario.render`` is not in ``usv_torchrl.scenario``'s layer). ``usv_torchrl``
#: names the package's ``__init__`` only: its own names (``__version__``) are the base; a name of its
#: lazy ``_EXPORTS`` counts as an import of the module that defines it.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # Modules that import nothing of the package: data locations, the user-error types.
    ("base", ("usv_torchrl", "usv_torchrl.resources", "usv_torchrl.errors")),
    ("scenario", ("usv_torchrl.scenario",)),  # maps, validation, the free water
    ("planning", ("usv_torchrl.planning",)),  # pure geometry: shortest path, routes
    ("envs", ("usv_torchrl.envs",)),
    # Policies that read the observation layout (potential field, path follower) and the networks.
    ("controllers/agents", ("usv_torchrl.controllers", "usv_torchrl.agents")),
    ("algorithms", ("usv_torchrl.algorithms",)),  # the learner families, their losses and buffer
    # The Hydra schema (it registers every family's schema), the factories, the loop, checkpoints.
    ("training", ("usv_torchrl.training", "usv_torchrl.config")),
    # Evaluation and its figures import each other (figures of metrics; a periodic evaluation
    # writes figures). scenario.render draws the planner's reference path: plotting, not scenario.
    ("evaluation/plotting", (
        "usv_torchrl.evaluation", "usv_torchrl.plotting", "usv_torchrl.scenario.render",
    )),
    ("entry points", (
        "usv_torchrl.train", "usv_torchrl.evaluate", "usv_torchrl.export", "usv_torchrl.report",
        "usv_torchrl.scenario.__main__", "usv_torchrl.cli",
    )),
)

LAZY_MARK = "# lazy:"


@dataclass(frozen=True)
class Import:
    path: Path  # the importing file
    line: int
    module: str  # the importing module
    target: str  # the imported usv_torchrl module (it may not exist: test_imported_modules_exist)
    in_function: bool
    marked_lazy: bool  # a ``# lazy: <why>`` comment on one of its lines


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def package_files() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE_DIR.rglob("*.py"))}


MODULES = package_files()


def lazy_exports() -> dict[str, str]:
    """``usv_torchrl._EXPORTS`` (public name -> module), read from the source."""
    for node in ast.parse((PACKAGE_DIR / "__init__.py").read_text()).body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if any(isinstance(t, ast.Name) and t.id == "_EXPORTS" for t in targets):
            return ast.literal_eval(node.value)
    return {}


EXPORTS = lazy_exports()


def layer_of(module: str) -> int | None:
    """Index in ``LAYERS`` of ``module``'s layer (None: no entry names it)."""
    best: tuple[int, int] | None = None
    for i, (_, names) in enumerate(LAYERS):
        for name in names:
            inside = module == name or (name != ROOT and module.startswith(name + "."))
            if inside and (best is None or len(name) > best[1]):
                best = (i, len(name))
    return None if best is None else best[0]


def _resolve(module: str, path: Path, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, path: Path) -> list[Import]:
    """Every import of a ``usv_torchrl`` module in ``path``, at the top and inside functions."""
    source = path.read_text()
    lines = source.splitlines()
    found: list[Import] = []

    def add(node: ast.stmt, target: str, in_function: bool) -> None:
        text = lines[node.lineno - 1: node.end_lineno]
        marked = any(LAZY_MARK in t and t.split(LAZY_MARK, 1)[1].strip() for t in text)
        found.append(Import(path, node.lineno, module, target, in_function, marked))

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                for alias in child.names:
                    if alias.name == ROOT or alias.name.startswith(ROOT + "."):
                        add(child, alias.name, in_function)
            elif isinstance(child, ast.ImportFrom):
                base = _resolve(module, path, child)
                if base == ROOT or base.startswith(ROOT + "."):
                    # ``from pkg import sub`` imports the submodule ``pkg.sub`` where there is one, and
                    # ``from usv_torchrl import X`` the module that X is exported from.
                    targets = {f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES
                               else EXPORTS.get(a.name, base) if base == ROOT else base for a in child.names}
                    for target in sorted(targets):
                        add(child, target, in_function)
            function = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            visit(child, in_function or function)

    visit(ast.parse(source, str(path)), False)
    return found


ALL_IMPORTS = [imp for module, path in MODULES.items() for imp in imports_of(module, path)]


def _where(imp: Import) -> str:
    return f"{imp.path.relative_to(REPO)}:{imp.line}"


def test_every_module_has_a_layer_and_every_entry_a_module():
    unmapped = sorted(m for m in MODULES if layer_of(m) is None)
    assert not unmapped, f"modules in no layer (add them to LAYERS in {Path(__file__).name}): {unmapped}"
    names = [name for _, entry in LAYERS for name in entry]
    stale = [n for n in names if not any(m == n or m.startswith(n + ".") for m in MODULES)]
    assert not stale, f"LAYERS names modules that do not exist: {stale}"


def test_imported_modules_exist():
    # A stale path in an import inside a function fails only when that function runs.
    missing = [f"{_where(i)}: {i.module} imports {i.target}, which does not exist" for i in ALL_IMPORTS
               if i.target not in MODULES]
    assert not missing, "\n".join(missing)


def test_imports_point_down_the_layers():
    upward = []
    for imp in ALL_IMPORTS:
        src, dst = layer_of(imp.module), layer_of(imp.target)
        if src is not None and dst is not None and dst > src:
            where = "inside a function" if imp.in_function else "at the top"
            upward.append(f"{_where(imp)}: {imp.module} ({LAYERS[src][0]}) -> {imp.target} "
                          f"({LAYERS[dst][0]}), {where}: up the layers")
    assert not upward, "imports that point up the layer order:\n" + "\n".join(upward)


def test_imports_inside_functions_say_why_they_are_lazy():
    inside = [i for i in ALL_IMPORTS if i.in_function]
    unmarked = [f"{_where(i)}: {i.module} imports {i.target}" for i in inside if not i.marked_lazy]
    listing = "\n".join(f"  {_where(i)}: {i.target}" for i in inside)
    assert not unmarked, (
        f"imports inside functions without a '{LAZY_MARK} <why>' comment (move them to the top of the"
        " file unless they keep start-up light):\n" + "\n".join(unmarked)
        + f"\nall {len(inside)} inside functions:\n" + listing
    )


def test_the_walker_sees_imports_inside_functions_and_their_marks(tmp_path):
    path = tmp_path / "usv_env.py"
    path.write_text(
        "from usv_torchrl.scenario import Scenario\n"
        "def f():\n"
        "    from usv_torchrl.training.run import open_run\n"
        "    from usv_torchrl.plotting import figures  # lazy: matplotlib\n"
    )
    found = [(i.target, i.in_function, i.marked_lazy) for i in imports_of("usv_torchrl.envs.usv_env", path)]
    assert found == [
        ("usv_torchrl.scenario", False, False),
        ("usv_torchrl.training.run", True, False),
        ("usv_torchrl.plotting.figures", True, True),
    ]
    assert layer_of("usv_torchrl.training.run") > layer_of("usv_torchrl.envs.usv_env")  # would fail the check
    # The longest name wins: render is not in the layer of the rest of scenario/.
    assert layer_of("usv_torchrl.scenario.render") > layer_of("usv_torchrl.scenario.schema")


@pytest.mark.e2e
def test_scenario_cli_check_starts_without_torch():
    # `python -m usv_torchrl.scenario check` validates and plans (shapely, networkx) without torch.
    code = (
        "import sys\n"
        "from usv_torchrl.scenario.__main__ import main\n"
        "assert main(['check', 'conf/scenario/paper_20x20.yaml']) == 0\n"
        "heavy = ('torch', 'torchrl', 'tensordict', 'matplotlib', 'hydra')\n"
        "assert not [m for m in heavy if m in sys.modules], [m for m in heavy if m in sys.modules]\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                         env=os.environ | {"PYTHONPATH": str(REPO)})
    assert out.returncode == 0, out.stderr
