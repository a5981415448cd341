"""The package's shape: one-way layers, no import cycles, no hidden imports, short modules.

Reads the source with ``ast`` (nothing is imported), so it checks every import statement,
at the top of a module or inside a function (a deferred import counts for the layers and
for the cycles alike):

    core -> physics -> plant -> tasks -> controllers -> sim -> analysis | video
        -> experiments | identification | envs | bench -> bridge -> cli

A module may import its own layer and the layers below it; ``analysis`` and ``video`` are
siblings and import neither each other. An import inside a function is allowed only for
the optional dependencies and the few places listed in :data:`DEFERRED`, each with its
reason.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

import hurex_mj

PACKAGE = Path(hurex_mj.__file__).resolve().parent
LAYERS = {"core": 0, "physics": 1, "plant": 2, "tasks": 3, "controllers": 4, "sim": 5, "analysis": 6, "video": 6,
          "experiments": 7, "identification": 7, "envs": 7, "bench": 7, "bridge": 8, "cli": 9}
#: Siblings on one layer that must not import each other.
SIBLINGS = {frozenset({"analysis", "video"})}
#: Top-level modules of the package and the layer they sit on (the package entry points).
TOP_LEVEL = {"hurex_mj": -1, "hurex_mj.__main__": 10}
#: Package data (no code) that the layers do not cover.
DATA = {"scenarios", "assets"}
#: (importing module, imported module) -> why the import is deferred into a function.
DEFERRED = {
    ("hurex_mj.cli", "hurex_mj.cli.app"): "MUJOCO_GL must be set before the command tree imports MuJoCo",
    ("hurex_mj.experiments.runs", "hurex_mj.video"): "video is an optional extra (Pillow, imageio-ffmpeg)",
    ("hurex_mj.plant.twin_batch", "hurex_mj.plant.native.compiled"):
        "it imports numba: only when a batch runs in the background",
    ("hurex_mj.plant.native.entry_points", "hurex_mj.plant.native.compiled"):
        "it imports numba: only when the native backend runs, so the Python backend works without numba",
}
#: Third-party modules that may be imported inside functions: optional extras.
OPTIONAL = {"PIL", "imageio_ffmpeg", "tqdm", "scipy", "numba", "ray", "pyarrow"}
MAX_LINES = 420


def _module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules(package: Path = PACKAGE) -> dict[str, Path]:
    return {_module_name(p, package): p for p in package.rglob("*.py") if "__pycache__" not in p.parts}


def _imports(path: Path, name: str) -> list[tuple[str, int, bool]]:
    """(imported module, line, inside a function) of every import in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                found.extend((alias.name, child.lineno, in_function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - child.level + 1] + [base]).strip(".")
                found.append((base, child.lineno, in_function))
                # `from hurex_mj.x import y` may import the submodule y
                for alias in child.names:
                    found.append((f"{base}.{alias.name}", child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return found


def _layer(module: str) -> int | None:
    if module in TOP_LEVEL:
        return TOP_LEVEL[module]
    parts = module.split(".")
    if parts[0] != "hurex_mj" or len(parts) < 2:
        return None
    return LAYERS.get(parts[1])


def _graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, every import counted (deferred ones too:
    a function-level import closes a cycle as surely as one at the top)."""
    modules = _modules(package)
    return {name: {target for target, _, _ in _imports(path, name) if target in modules and target != name}
            for name, path in modules.items()}


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every import cycle that a depth-first walk of `graph` meets, each as a path that ends
    where it starts. A package importing its own submodules (to re-export them) is not a
    cycle: a submodule is imported after its package anyway."""
    edges = {m: {t for t in ts if not t.startswith(m + ".")} for m, ts in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for target in sorted(edges.get(node, ())):
            if state.get(target) == 1:
                cycles.append(stack[stack.index(target):] + [target])
            elif target not in state:
                visit(target)
        stack.pop()
        state[node] = 2

    for module in sorted(edges):
        if module not in state:
            visit(module)
    return cycles


def test_every_module_belongs_to_a_layer() -> None:
    stray = [m for m in _modules() if _layer(m) is None and m.split(".")[1] not in DATA]
    assert not stray, f"modules outside every layer: {stray}"


def test_imports_point_down_the_layers() -> None:
    modules = _modules()
    wrong = []
    for name, path in modules.items():
        own = _layer(name)
        for target, line, _ in _imports(path, name):
            if target not in modules or _layer(target) is None or own is None:
                continue
            theirs = _layer(target)
            room, other = (m.split(".")[1] if "." in m else "" for m in (name, target))
            if theirs > own or (theirs == own and frozenset({room, other}) in SIBLINGS):
                wrong.append(f"{path.relative_to(PACKAGE.parent)}:{line} ({name}, layer {own}) imports "
                             f"{target} (layer {theirs})")
    assert not wrong, "imports pointing up the layers:\n" + "\n".join(wrong)


def test_no_import_cycles() -> None:
    cycles = find_cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_cycle_check_finds_a_cycle_inside_a_room(tmp_path: Path) -> None:
    """Two modules of one room, one importing the other at the top and the other importing
    it back inside a function (the shape sim.build <-> sim.scenario had): a cycle; a package
    re-exporting its submodules is none."""
    room = tmp_path / "hurex_mj" / "sim"
    room.mkdir(parents=True)
    (tmp_path / "hurex_mj" / "__init__.py").write_text('"""Top."""\n')
    (room / "__init__.py").write_text('"""Room."""\nfrom hurex_mj.sim import build, scenario\n')
    (room / "build.py").write_text('"""Build."""\nfrom hurex_mj.sim.scenario import parse\n')
    (room / "scenario.py").write_text('"""Scenario."""\n\n\ndef parse():\n'
                                      '    from hurex_mj.sim import build  # deferred\n    return build\n')
    graph = _graph(tmp_path / "hurex_mj")
    assert "hurex_mj.sim.build" in graph["hurex_mj.sim.scenario"]  # the deferred import is an edge
    assert find_cycles(graph) == [["hurex_mj.sim.build", "hurex_mj.sim.scenario", "hurex_mj.sim.build"]]
    assert find_cycles({"a": {"a.b"}, "a.b": {"a.c"}, "a.c": set()}) == []
    assert find_cycles({"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}}) == [["a.x", "a.y", "a.z", "a.x"]]


def test_no_hidden_imports_but_the_listed_ones() -> None:
    modules = _modules()
    hidden = []
    for name, path in modules.items():
        for target, line, in_function in _imports(path, name):
            if not in_function:
                continue
            if target.split(".")[0] in OPTIONAL or target.split(".")[0] not in ("hurex_mj", "mujoco", "dm_control",
                                                                                "matplotlib", "numpy"):
                continue
            if target not in modules and target.rpartition(".")[0] in modules:
                continue  # the `from x import name` entry of a name, not a module
            if target in modules and any(t.startswith(target + ".") and (name, t) in DEFERRED
                                         for t, _, inner in _imports(path, name) if inner):
                continue  # the package half of a listed `from package import module`
            if (name, target) in DEFERRED:
                continue
            hidden.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target} inside a function")
    assert not hidden, "imports hidden in functions (move them to the top, or list them with a reason):\n" + \
        "\n".join(hidden)


def test_the_deferred_imports_listed_still_exist() -> None:
    """Each allowance is used (a stale one would hide a new hidden import)."""
    modules = _modules()
    used = {(name, target) for name, path in modules.items() for target, _, inner in _imports(path, name) if inner}
    assert set(DEFERRED) <= used, f"unused allowances: {sorted(set(DEFERRED) - used)}"


def test_modules_are_short() -> None:
    long = {str(p.relative_to(PACKAGE.parent)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_every_module_states_its_job_in_its_first_line() -> None:
    missing = []
    for name, path in _modules().items():
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
        if not doc or not doc.splitlines()[0].strip():
            missing.append(name)
    assert not missing, f"modules without a first docstring line: {missing}"


@pytest.mark.parametrize("module", ["hurex_mj.sim.runlog", "hurex_mj.analysis.metrics", "hurex_mj.analysis.targets",
                                    "hurex_mj.analysis.report", "hurex_mj.sim.scenario", "hurex_mj.controllers"])
def test_modules_below_the_simulator_load_without_mujoco(module: str) -> None:
    code = f"import sys, {module}; print('mujoco' in sys.modules, 'dm_control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd="/", capture_output=True, text=True, check=True,
                         env=dict(os.environ))
    assert out.stdout.split() == ["False", "False"], f"{module} loads MuJoCo"
