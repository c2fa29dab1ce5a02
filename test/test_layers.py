"""The layers point one way: what does not simulate never loads DART, and no module imports itself back."""

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "npc_ga"

NO_DART = """
import sys
from npc_ga.config import RunConfig, load_yaml
config = load_yaml("config/paper.yaml")
RunConfig.from_json(config.to_json())
assert config.sim.standing_pelvis_height > config.sim.fall_height
import npc_ga.cli, npc_ga.ga, npc_ga.record, npc_ga.resume, npc_ga.sim, npc_ga.watch.render, npc_ga.watch.bvh
import npc_ga.nodes.coordinator
print(sorted(m for m in sys.modules if m.split(".")[0] == "dartpy"))
"""


def test_config_ga_record_and_the_coordinator_do_not_load_dart():
    out = subprocess.run(
        [sys.executable, "-c", NO_DART], cwd=PACKAGE.parent, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_simulator_still_loads_it_on_first_use():
    code = "import sys, npc_ga.sim; npc_ga.sim.Simulator; print('dartpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "True", out.stderr


def _imports(path: Path) -> set[str]:
    """Return the npc_ga modules `path` imports, at any depth of the file (lazy imports count too)."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if module.endswith(".__init__"):
        module = module[: -len(".__init__")]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out |= {n for n in names if n.startswith("npc_ga") and n != module}
    return out


def _graph() -> dict[str, set[str]]:
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    # an import of a package's name imports its __init__; 'from pkg import mod' imports pkg.mod
    return {name: {i for i in _imports(path) if i in modules} for name, path in modules.items()}


def _cycle(graph: dict[str, set[str]]):
    """Return one import cycle as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_import_graph_has_no_cycle():
    graph = _graph()
    # a package's __init__ re-exporting its own submodules is no cycle of the layers
    for name in graph:
        graph[name] = {i for i in graph[name] if not name.startswith(i + ".")}
    assert _cycle(graph) is None


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
