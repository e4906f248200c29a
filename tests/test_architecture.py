"""The layout's rules, checked on the source: no import cycle anywhere in ``hwround``, between modules or between
its packages, and the simulation core (config -> scenarios -> traffic -> task) never imports a layer above it."""

import ast
from pathlib import Path

import hwround

ROOT = Path(hwround.__file__).parent
#: Lowest layer first; a module may import its own layer and those listed before it.
CORE_LAYERS = ("config", "scenarios", "traffic", "task")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in ROOT.rglob("*.py")}


def _type_checking_only(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports_of(module: str) -> set[str]:
    """The hwround modules ``module`` imports at run time, at the top or inside functions (a function-level
    import is still an edge: it runs); ``if TYPE_CHECKING:`` blocks are annotations only."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if _type_checking_only(child):
                continue
            if isinstance(child, ast.ImportFrom) and child.level == 0 and (child.module or "").startswith("hwround"):
                for alias in child.names:
                    full = f"{child.module}.{alias.name}"
                    found.add(full if full in MODULES else child.module)
            elif isinstance(child, ast.Import):
                found.update(a.name for a in child.names if a.name.startswith("hwround"))
            visit(child)

    visit(ast.parse(MODULES[module].read_text()))
    return {m for m in found if m in MODULES and m != module}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path [a, b, ..., a], or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def dfs(v: str) -> list[str] | None:
        state[v] = 1
        path.append(v)
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                return path[path.index(w) :] + [w]
            if w not in state and (cycle := dfs(w)):
                return cycle
        state[v] = 2
        path.pop()
        return None

    for v in sorted(graph):
        if v not in state and (cycle := dfs(v)):
            return cycle
    return None


def test_find_cycle_finds_one_and_only_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_in_hwround():
    graph = {m: imports_of(m) for m in MODULES}
    assert len(graph) > 40  # the walk found the package
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_no_import_cycle_between_the_packages():
    # hwround.traffic.simulator -> hwround.traffic, etc.: a cycle here means two layers lean on each other.
    def package(module: str) -> str:
        return ".".join(module.split(".")[:2])

    graph: dict[str, set[str]] = {}
    for module in MODULES:
        graph.setdefault(package(module), set()).update(
            package(m) for m in imports_of(module) if package(m) != package(module)
        )
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))
    assert "hwround.rendering" in graph["hwround.envs"]  # gymnasium's render(): frames come from below


def test_the_simulation_core_never_imports_a_layer_above_it():
    layer_of = {name: k for k, name in enumerate(CORE_LAYERS)}
    for module in MODULES:
        parts = module.split(".")
        if len(parts) < 2 or parts[1] not in layer_of:
            continue
        own = layer_of[parts[1]]
        for imported in imports_of(module):
            top = imported.split(".")[1] if "." in imported else ""
            allowed = top in layer_of and layer_of[top] <= own
            assert allowed, f"{module} imports {imported}: {parts[1]} may import only {list(CORE_LAYERS[: own + 1])}"
