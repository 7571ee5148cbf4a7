"""The package's layers: no import cycle between its subpackages, counting
the imports inside functions (an import deferred into a function still
makes one layer need the other), and the batch layer below the layers that
run many jobs."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "drake_ivc"


def _unit(module: str) -> str:
    """A module's layer: its subpackage (drake_ivc.X for a package X), or
    the top-level module itself."""
    parts = module.split(".")
    return ".".join(parts[:2])


def _imports(path: Path) -> set[str]:
    """The drake_ivc modules a file imports anywhere (functions included)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.startswith("drake_ivc."))
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("drake_ivc."):
                names.add(node.module)
            elif node.module == "drake_ivc":
                names.update(f"drake_ivc.{a.name}" for a in node.names)
    return names


def layer_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Layer -> the other layers its files import."""
    graph: dict[str, set[str]] = {}
    for path in root.rglob("*.py"):
        module = ".".join(("drake_ivc", *path.relative_to(root).with_suffix("").parts))
        module = module.removesuffix(".__init__")
        unit = _unit(module)
        targets = {_unit(m) for m in _imports(path)} - {unit, "drake_ivc"}
        graph.setdefault(unit, set()).update(targets)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle as a path [a, b, ..., a], or None (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (cycle := visit(target)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_no_import_cycle_between_layers():
    assert find_cycle(layer_graph()) is None, " -> ".join(find_cycle(layer_graph()))


def test_the_batch_layer_knows_no_job_kind():
    graph = layer_graph()
    above = {"drake_ivc.experiments", "drake_ivc.limit", "drake_ivc.report", "drake_ivc.cli"}
    assert not graph["drake_ivc.batch"] & above, graph["drake_ivc.batch"] & above


def test_the_cycle_finder_finds_a_cycle_inside_a_function(tmp_path):
    # Negative control: a deferred import that closes a loop is a cycle.
    for name, text in {
        "a/__init__.py": "",
        "a/x.py": "def f():\n    from drake_ivc.b.y import g\n",
        "b/__init__.py": "",
        "b/y.py": "import drake_ivc.a.x\n",
    }.items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text(text)
    cycle = find_cycle(layer_graph(tmp_path))
    assert cycle is not None and set(cycle) == {"drake_ivc.a", "drake_ivc.b"}


def _readme_layers() -> dict[str, set[str]]:
    """The README's table of layers: layer -> the layers it may import."""
    import re

    readme = (PACKAGE.parent / "README.md").read_text()
    table = readme[readme.index("| layer | what it holds | may import |") :]
    allowed = {}
    for line in table.splitlines()[2:]:
        if not line.startswith("| `drake_ivc/"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        name = re.match(r"`drake_ivc/([a-z_]+)(?:\.py|/)`", cells[0]).group(1)
        may = cells[2]
        allowed[f"drake_ivc.{name}"] = (
            None if may == "every layer" else {f"drake_ivc.{m.strip()}" for m in may.split(",")
                                               if m.strip() not in ("—", "")}
        )  # fmt: skip
    return allowed


def test_every_layer_imports_only_what_the_readme_allows():
    allowed = _readme_layers()
    free = {"drake_ivc.errors", "drake_ivc.io", "drake_ivc.scenarios"}
    graph = layer_graph()
    assert set(graph) - free - {"drake_ivc"} == set(allowed), "a layer the README omits"
    for layer, imports in graph.items():
        if layer in free or layer == "drake_ivc" or allowed[layer] is None:
            continue
        extra = imports - allowed[layer] - free
        assert not extra, f"{layer} imports {sorted(extra)}, beyond README's 'may import'"
