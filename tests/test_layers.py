"""The package's layers, read from its imports: every import points down, and none hides in a
function.

The order is written once, here. A module may import from its own folder or from a lower floor;
folders on one floor do not import each other. The top floor, above ``cli/``, holds the
``python -m`` shims: the modules directly in ``hri_demo/`` (``run.py`` ...) and a folder's
``__main__.py`` (``python -m hri_demo.tasks``), which only hand over to their ``cli/`` command.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "hri_demo"

#: floor of each folder of the package, bottom first
FLOORS: dict[str, int] = {
    "vocab": 0,  # shared vocabulary: paths, names, moves, records, tokenization, errors, workers
    "sim": 1,
    "tasks": 1,
    "model": 1,
    "scoring": 2,
    "envs": 3,
    "policies": 4,
    "data": 5,
    "training": 6,
    "harness": 7,
    "cli": 8,
}
TOP_FLOOR = max(FLOORS.values()) + 1  # the package's own modules: `python -m hri_demo.run` etc.


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _folder(path: Path) -> str | None:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else None


def _floor(folder: str | None, module: str) -> int:
    if module == "__main__":
        return TOP_FLOOR
    if folder is None:
        return 0 if module == "__init__" else TOP_FLOOR
    return FLOORS[folder]


def _imports(tree: ast.AST):
    """(line, imported package module, whether inside a function or class) of each import."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
            if node.module == "hri_demo":
                names = [f"hri_demo.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            if name == "hri_demo" or name.startswith("hri_demo."):
                yield node.lineno, name, node.col_offset > 0


def _target_floor(name: str) -> tuple[str | None, int]:
    parts = name.split(".")
    if len(parts) == 1:
        return None, 0
    if parts[1] in FLOORS:
        return parts[1], FLOORS[parts[1]]
    if (PACKAGE / parts[1]).is_dir():
        raise AssertionError(f"folder hri_demo/{parts[1]} has no floor in FLOORS")
    return None, _floor(None, parts[1])


def test_a_folders_main_module_is_a_shim_on_the_top_floor():
    assert _floor("tasks", "__main__") == TOP_FLOOR > FLOORS["cli"]
    for path in PACKAGE.rglob("__main__.py"):
        imports = [name for _, name, _ in _imports(ast.parse(path.read_text()))]
        assert all(name.startswith("hri_demo.cli.") for name in imports), path
        assert len(path.read_text().splitlines()) <= 9, f"{path} is more than a shim"


def test_every_folder_of_the_package_has_a_floor():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == set(FLOORS)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_every_import_points_down_a_floor_or_stays_in_its_folder(path: Path):
    folder = _folder(path)
    floor = _floor(folder, path.stem)
    bad = []
    for line, name, inner in _imports(ast.parse(path.read_text())):
        target_folder, target_floor = _target_floor(name)
        if inner:
            bad.append(f"line {line}: {name} imported inside a function")
        elif target_folder == folder and folder is not None:
            continue
        elif target_floor >= floor:
            bad.append(f"line {line}: {name} (floor {target_floor}) from floor {floor}")
    assert not bad, "\n".join(bad)


def test_no_two_modules_import_each_other_in_a_circle():
    graph: dict[str, set[str]] = {}
    for path in _modules():
        name = ".".join(("hri_demo", *path.relative_to(PACKAGE).with_suffix("").parts))
        name = name.removesuffix(".__init__")
        graph[name] = {n for _, n, _ in _imports(ast.parse(path.read_text()))}
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(node: str, trail: list[str]):
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                raise AssertionError(" -> ".join([*trail, node, nxt]))
            if nxt in graph and not state.get(nxt):
                visit(nxt, [*trail, node])
        state[node] = 2

    for node in sorted(graph):
        if not state.get(node):
            visit(node, [])
