"""The import graph's layers (docs/design.md): every import points down, and nothing cycles.

Read from the source with `ast`, without importing anything: an import at module level (run
when the module is imported) may only name a module of its own layer or of a lower one; an
import deferred into a function may too, except the few upward calls listed in
`DEFERRED_UPWARD`, each one line that hands over to a higher layer on purpose.
"""

import ast
import pathlib

import pytest

SRC = pathlib.Path(__file__).resolve().parent.parent / "src"
LAYERS = ("core", "envs", "agents", "robot", "training", "experiments", "app")
"""From the bottom up. app: the package's entry points (``ctco``, ``ctco.cli``, ``ctco.demo``)."""

DEFERRED_UPWARD = {
    ("ctco.agents.base", "ctco.training.loop"): "Agent.learn, the SB3 surface, runs the loop",
}


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted((SRC / "ctco").rglob("*.py"))}


def layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in LAYERS:
        return parts[1]
    return "app"


def imported(module: str, node: ast.ImportFrom | ast.Import) -> list[str]:
    """The ctco modules an import statement names (``from pkg import submodule`` names the
    submodule; ``from pkg import name`` the package)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "ctco"]
    if node.level:  # relative imports are not used in ctco
        raise AssertionError(f"{module}: a relative import")
    if node.module is None or node.module.split(".")[0] != "ctco":
        return []
    names = [f"{node.module}.{a.name}" for a in node.names]
    return [n if n in MODULES else node.module for n in names]


def imports(module: str) -> tuple[set[str], set[str]]:
    """The ctco modules ``module`` imports when it is imported, and those it imports later
    (in a function). Imports under ``if TYPE_CHECKING:`` are for the type checker only."""
    tree = ast.parse(MODULES[module].read_text())
    now: set[str] = set()
    later: set[str] = set()

    def visit(node: ast.AST, deferred: bool) -> None:
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            return
        if isinstance(node, ast.Import | ast.ImportFrom):
            (later if deferred else now).update(imported(module, node))
        for child in ast.iter_child_nodes(node):
            inner = isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            visit(child, deferred or inner)

    visit(tree, False)
    return now - {module}, later - {module}


GRAPH = {m: imports(m) for m in MODULES}


def test_the_layers_are_what_the_tree_shows():
    assert {layer(m) for m in MODULES} == set(LAYERS)
    flat = sorted(m for m in MODULES if m.count(".") == 1 and layer(m) == "app")
    assert flat == ["ctco._moved", "ctco.cli", "ctco.demo"]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module):
    now, later = GRAPH[module]
    rank = LAYERS.index(layer(module))
    for target in sorted(now | later):
        allowed = LAYERS.index(layer(target)) <= rank
        if target in later and (module, target) in DEFERRED_UPWARD:
            allowed = True
        assert allowed, (
            f"{module} ({layer(module)}) imports {target} ({layer(target)})"
            f"{' in a function' if target not in now else ''}: imports point down "
            f"through {' < '.join(LAYERS)}"
        )


def test_no_import_cycle_at_import_time():
    state: dict[str, str] = {}

    def visit(module: str, path: list[str]) -> None:
        state[module] = "open"
        for target in sorted(GRAPH[module][0]):
            if target not in GRAPH:
                continue
            if state.get(target) == "open":
                cycle = [*path[path.index(target) :], target] if target in path else [target]
                raise AssertionError("an import cycle: " + " -> ".join(cycle))
            if target not in state:
                visit(target, [*path, target])
        state[module] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])


def test_the_checker_sees_an_upward_import(tmp_path):
    """The check can fail: an agent that imported the loop at module level would be caught."""
    source = "from ctco.training.loop import train\n"
    node = ast.parse(source).body[0]
    assert isinstance(node, ast.ImportFrom)
    (target,) = imported("ctco.agents.base", node)
    assert LAYERS.index(layer(target)) > LAYERS.index(layer("ctco.agents.base"))


def test_old_flat_import_paths_still_work():
    import ctco.loop
    import ctco.timing
    from ctco.evaluate import run_episode

    import ctco
    import ctco.training.loop
    from ctco import _moved
    from ctco.training.evaluate import run_episode as moved

    assert ctco.loop is ctco.training.loop
    assert run_episode is moved
    assert ctco.timing.gamma_step(0.02) == ctco.core.timing.gamma_step(0.02)
    for old, new in _moved.MOVED.items():
        assert new in MODULES, f"{old} points at {new}, which does not exist"


def test_the_agents_and_the_loop_import_no_physics_engine():
    """A machine without MuJoCo (the GPU check's) can train the agents on a gymnasium env:
    MuJoCo and dm_control load only when one of their tasks is asked for."""
    import subprocess
    import sys

    code = (
        "import sys, gymnasium, ctco, ctco.agents, ctco.training.loop, ctco.training.realtime; "
        "from ctco.envs import executor, timed_env; "
        "print(sorted(m for m in ('mujoco', 'dm_control') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
