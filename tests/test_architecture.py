"""The package's layering (README "Package map"): imports point one way, nothing imports cli.

Read from the source files (static), so it checks the code as written, lazy imports included.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "drake_singular"

#: Each top-level part of the package and the parts it may import. Listed bottom-up.
ALLOWED = {
    "errors": set(),
    "_json": set(),
    "opspace": {"errors"},
    "kernels": {"errors"},
    "singularities": {"errors", "opspace"},
    "laws": {"errors", "opspace", "singularities", "kernels"},
    "systems": {"errors", "opspace", "singularities", "laws", "kernels"},
    "robots": {"errors", "singularities"},
    "scenarios": {"errors", "opspace", "singularities", "laws", "systems", "robots", "_json"},
    "viz": {"errors", "robots", "singularities"},
    "experiments": {
        "errors",
        "_json",
        "opspace",
        "singularities",
        "laws",
        "systems",
        "robots",
        "scenarios",
        "viz",
    },  # fmt: skip
    "cli": {
        "errors",
        "_json",
        "opspace",
        "singularities",
        "laws",
        "systems",
        "robots",
        "scenarios",
        "viz",
        "experiments",
    },  # fmt: skip
}


def _part(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _imported_parts(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return {
        n.split(".")[1] for n in names if n.startswith("drake_singular.") and len(n.split(".")) > 1
    }


SOURCES = sorted(p for p in PACKAGE.rglob("*.py") if _part(p) != "__init__")


def test_every_part_is_known():
    assert {_part(p) for p in SOURCES} <= set(ALLOWED)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    part = _part(path)
    bad = _imported_parts(path) - ALLOWED[part] - {part}
    assert not bad, f"{path.relative_to(PACKAGE)} ({part}) imports {sorted(bad)}"


def test_allowed_graph_is_acyclic():
    done = set()

    def visit(node, stack):
        assert node not in stack, f"cycle: {stack + [node]}"
        if node in done:
            return
        for dep in ALLOWED[node]:
            visit(dep, stack + [node])
        done.add(node)

    for node in ALLOWED:
        visit(node, [])
    assert done == set(ALLOWED)


#: What the compiled kernels may import besides ``errors`` (no Drake, no Python objects;
#: hashlib and pathlib for the package's own numba-cache check in kernels/__init__.py).
KERNEL_IMPORTS = {
    "numpy", "numba", "llvmlite", "scipy", "glob", "os", "math", "__future__", "hashlib",
    "pathlib",
}  # fmt: skip


@pytest.mark.parametrize("path", sorted((PACKAGE / "kernels").glob("*.py")), ids=lambda p: p.name)
def test_kernels_import_only_numerics(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
        elif isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
    assert roots - {"drake_singular"} <= KERNEL_IMPORTS, sorted(roots)
