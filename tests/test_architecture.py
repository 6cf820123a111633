"""The package's layering: every import points down, and no two modules import each other.

The intended order is written once, here, bottom to top. A package (or top-level module) may
import only from rooms on lower floors; rooms on one floor are independent of each other. A new
package must be given its floor here, which is the point: where it sits is a design decision.
Imports inside ``if TYPE_CHECKING:`` blocks are annotations only and do not count; imports
inside functions do (they are real dependencies, only deferred).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import seqmotion

PACKAGE_ROOT = Path(seqmotion.__file__).resolve().parent

FLOORS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("fileio",),
    ("rotations", "devices", "configs"),
    ("skeleton", "timeline", "presets"),
    ("representation",),
    ("data",),
    ("model",),
    ("modelio",),
    ("export", "render"),
    ("pipeline",),
    ("synth",),
    ("training",),
    ("evaluation",),
    ("official",),
    ("experiments",),
    ("cli",),
)
FLOOR_OF = {room: level for level, rooms in enumerate(FLOORS) for room in rooms}
assert len(FLOOR_OF) == sum(map(len, FLOORS)), "a room is listed on two floors"
# The package root (``seqmotion/__init__``, only ``__version__``) and its entry point.
ENTRY_POINTS = {"__init__", "__main__"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(tree: ast.AST, module: str, is_package: bool) -> Iterator[str]:
    """Every ``seqmotion`` name ``tree`` imports from, outside ``if TYPE_CHECKING:`` blocks.

    ``from P import N`` yields both ``P`` and ``P.N``; :func:`_import_graph` keeps ``P.N`` when it
    is a module (importing a submodule through its package is a dependency on the submodule).
    """
    def visit(node: ast.AST) -> Iterator[str]:
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
            yield from (name for child in node.orelse for name in visit(child))
            return
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            for alias in node.names:
                yield f"{target}\0{alias.name}"
        for child in ast.iter_child_nodes(node):
            yield from visit(child)

    yield from (name for name in visit(tree) if name.split("\0")[0] == "seqmotion" or name.startswith("seqmotion."))


def _import_graph() -> dict[str, set[str]]:
    """Module -> the seqmotion modules it imports (names that are not modules are dropped)."""
    files = {_module_name(path): path for path in PACKAGE_ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        targets = set()
        for name in _runtime_imports(tree, module, path.name == "__init__.py"):
            parent, _, member = name.partition("\0")
            submodule = f"{parent}.{member}"
            targets.add(submodule if member and submodule in files else parent)
        graph[module] = (targets & set(files)) - {module}
    return graph


def _room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_room_has_a_floor() -> None:
    rooms = {_room(module) for module in _import_graph()} - ENTRY_POINTS
    assert rooms - set(FLOOR_OF) == set(), "give every new package or top-level module its floor in FLOORS"
    assert set(FLOOR_OF) - rooms == set(), "FLOORS names a room that no longer exists"


def _upward(graph: dict[str, set[str]]) -> list[str]:
    """``module -> target`` for every import that does not point to a lower floor."""
    upward = []
    for module, targets in graph.items():
        room = _room(module)
        if room in ENTRY_POINTS:
            continue
        for target in targets:
            other = _room(target)
            if other == room or target == "seqmotion":  # the package root: __version__, below everything
                continue
            if other in ENTRY_POINTS or FLOOR_OF[other] >= FLOOR_OF[room]:
                upward.append(f"{module} -> {target}")
    return sorted(upward)


def test_every_import_points_down() -> None:
    upward = _upward(_import_graph())
    assert upward == [], "imports that do not point down:\n" + "\n".join(upward)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                connect(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            connect(node)
    return found


def test_no_import_cycles_between_modules() -> None:
    # A module that imports a name through its own package's __init__ (which imports that
    # module back) is a cycle too: import siblings from their own modules.
    assert _cycles(_import_graph()) == []


def test_the_checker_sees_a_cycle_and_an_upward_import() -> None:
    graph = {"seqmotion.a": {"seqmotion.b"}, "seqmotion.b": {"seqmotion.c"}, "seqmotion.c": {"seqmotion.a"},
             "seqmotion.d": set()}
    assert _cycles(graph) == [["seqmotion.a", "seqmotion.b", "seqmotion.c"]]
    tree = ast.parse("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import seqmotion.cli\n"
                     "def f():\n    from seqmotion.training import loop\n")
    assert set(_runtime_imports(tree, "seqmotion.model.x", False)) == {"seqmotion.training\0loop"}
    # A deferred import from evaluation into cli, one between rooms of one floor, and one through
    # the package's own __init__ are caught; imports that point down are not.
    graph = {"seqmotion.evaluation.quality": {"seqmotion.cli.options", "seqmotion.model.config"},
             "seqmotion.export.bvh": {"seqmotion.render.encode", "seqmotion.rotations"},
             "seqmotion.model.config": {"seqmotion", "seqmotion.__main__"},
             "seqmotion.cli.options": {"seqmotion.pipeline.options"}}
    assert _upward(graph) == ["seqmotion.evaluation.quality -> seqmotion.cli.options",
                              "seqmotion.export.bvh -> seqmotion.render.encode",
                              "seqmotion.model.config -> seqmotion.__main__"]


def test_the_package_root_imports_nothing_of_its_own() -> None:
    # Every room may read seqmotion.__version__, so the root must sit below them all.
    assert _import_graph()["seqmotion"] == set()
