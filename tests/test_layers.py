"""The architecture as DESIGN.md draws it ("Layers"), held by reading the imports of every
module (module level and inside functions alike: a lazy import is a dependency too)."""

from __future__ import annotations

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: The package folders of the source tree (``pyproject.toml``'s package-dir).
FOLDERS = {
    "cagegrasp": "cagegrasp",
    "cagegrasp.quality": "quality",
    "cagegrasp.objects": "objects",
    "cagegrasp.planner": "planner",
}

#: The planner's applications and cross-checks: the planning core imports none of them.
APPLICATIONS = ("cli", "bench", "paper", "show", "export")
CROSS_CHECKS = ("escape", "physics")

#: The hand models' classes: only the table of hand kinds may tell them apart.
HAND_TYPES = {"HandModel", "GripperModel", "UrdfHandModel"}


def _modules() -> dict[str, str]:
    out = {}
    for pkg, folder in FOLDERS.items():
        base = os.path.join(ROOT, folder)
        for dirpath, dirnames, files in os.walk(base):
            dirnames[:] = [d for d in dirnames if d not in ("cpp", "__pycache__")]
            if pkg == "cagegrasp" and dirpath != base:
                continue
            for f in files:
                if f.endswith(".py"):
                    rel = os.path.relpath(os.path.join(dirpath, f), base)[:-3]
                    parts = [p for p in rel.split(os.sep) if p != "__init__"]
                    out[".".join([pkg, *parts])] = os.path.join(dirpath, f)
    return out


MODULES = _modules()


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:`` (imports for the type
    checker only: no dependency when the code runs)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and getattr(child.test, "id", None) == "TYPE_CHECKING":
                todo.extend(child.orelse)
                continue
            todo.append(child)


def _imports(path: str) -> set[str]:
    """The cagegrasp modules a file imports when it runs (a ``from P import name`` of a
    submodule counts as that submodule, of anything else as ``P``)."""
    out = set()
    for node in _runtime_nodes(ast.parse(open(path).read())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cagegrasp"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.add(sub if sub in MODULES or sub.endswith("._core") else node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("cagegrasp")}
    return {m for m in out if m in MODULES}


GRAPH = {m: _imports(p) - {m} for m, p in MODULES.items()}


def _cycles() -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def test_the_module_list_is_the_tree():
    assert "cagegrasp.planner.hands.table" in MODULES
    assert "cagegrasp.quality.robustness" in MODULES
    assert len(MODULES) > 90
    assert "cagegrasp.planner.hands.table" in GRAPH["cagegrasp.planner.planning"] | {
        m for d in GRAPH["cagegrasp.planner.planning"] for m in GRAPH[d]
    }


def test_no_import_cycles():
    assert _cycles() == []


def _planner_part(module: str) -> str | None:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "planner" else None


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_the_layers(module):
    imported = GRAPH[module]
    layer = module.split(".")[1] if "." in module else "cagegrasp"
    if layer == "quality":
        assert not {m for m in imported if m.split(".")[1] in ("objects", "planner")}
    if layer == "objects":
        assert not {m for m in imported if m.split(".")[1] == "planner"}
    part = _planner_part(module)
    if part is None:
        return
    ups = APPLICATIONS if part in CROSS_CHECKS else APPLICATIONS + CROSS_CHECKS
    if part in APPLICATIONS:
        return
    wrong = sorted(m for m in imported if _planner_part(m) in ups)
    assert wrong == [], f"{module} imports {wrong}"


#: The hand kinds' names: a comparison with one of them is a hand kind asked by name.
KIND_NAMES = {"urdf", "gripper", "spread"}


def _asks_the_hand_type(path: str) -> list[int]:
    """Lines of ``isinstance(x, <a hand model class>)`` (by name or through its module), of
    ``getattr(x, "kind", ...)``, and of comparisons with a hand kind's name (``==``, ``!=``,
    ``in`` a literal collection).  A comparison with a kind class's own ``kind``
    (``h.kind != ParallelGripper.kind``: a simulated scene checking that a document is of its
    kind) is the table's vocabulary, and allowed."""
    lines = []
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance":
            names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
            names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
            if names & HAND_TYPES:
                lines.append(node.lineno)
        if (
            isinstance(node, ast.Call)
            and getattr(node.func, "id", None) == "getattr"
            and len(node.args) > 1
            and isinstance(node.args[1], ast.Constant)
            and node.args[1].value == "kind"
        ):  # a kind read past the table (``hand_kind(h).kind`` is the table's)
            lines.append(node.lineno)
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            values = [s.value for s in sides if isinstance(s, ast.Constant)]
            for s in sides:
                if isinstance(s, ast.Tuple | ast.List | ast.Set):
                    values += [e.value for e in s.elts if isinstance(e, ast.Constant)]
            if KIND_NAMES & {v for v in values if isinstance(v, str)}:
                lines.append(node.lineno)
    return lines


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("cagegrasp.planner.")))
def test_only_the_table_tells_hand_kinds_apart(module):
    """The planner asks a hand's kind (:func:`cagegrasp.planner.hands.hand_kind`), never which
    model class it has; the hand models (``objects/``) check their own ``kind`` field."""
    if module.startswith("cagegrasp.planner.hands."):
        return
    assert _asks_the_hand_type(MODULES[module]) == []


def test_the_hand_type_check_finds_what_it_looks_for(tmp_path):
    src = tmp_path / "x.py"
    src.write_text(
        "if isinstance(h, GripperModel | UrdfHandModel):\n    pass\nk = h.kind == 'urdf'\n"
        "isinstance(h, gripper.GripperModel)\nk = h.kind in ('gripper', 'x')\n"
        "k = h.kind == ParallelGripper.kind\nk = h.name == 'three'\n"
        "k = getattr(h, 'kind', None)\n"
    )
    assert _asks_the_hand_type(str(src)) == [1, 3, 4, 5, 8]
