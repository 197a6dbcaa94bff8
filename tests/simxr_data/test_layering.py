"""The import rules of docs/ARCHITECTURE.md ("Layering"), checked on the source: every import a
module runs (not those under ``if TYPE_CHECKING:``, which only name types), resolved to the
package module it names."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LEAVES = ("cameras", "skeleton", "rotations", "errors", "atomic", "randomness", "frame_records", "timing")
PRODUCERS = ("body", "randomize", "render", "adt", "builtin", "importers", "scene_mesh")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _runtime_imports(path: Path) -> set[str]:
    """Absolute names of the package modules ``path`` imports when it runs."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.add(name)
            found.update(f"{name}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(), str(path)))
    return {n for n in found if n.split(".")[0] in ("simxr_data", "simxr_bench")}


MODULES = {
    _module_name(p): _runtime_imports(p)
    for package in ("simxr_data", "simxr_bench")
    for p in sorted((ROOT / package).rglob("*.py"))
}


def _under(name: str, *prefixes: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _violations(importers: tuple[str, ...], forbidden: tuple[str, ...], exempt: tuple[str, ...] = ()) -> list[str]:
    return sorted(
        f"{module} imports {name}"
        for module, names in MODULES.items()
        if _under(module, *importers) and not _under(module, *exempt)
        for name in names
        if _under(name, *forbidden)
    )


RULES = {
    "the data side never imports the benchmark": (("simxr_data",), ("simxr_bench",), ()),
    "the leaves (cameras, skeleton, rotations, errors, atomic, randomness) import no producer, storage or CLI": (
        tuple(f"simxr_data.{m}" for m in LEAVES),
        tuple(f"simxr_data.{m}" for m in (*PRODUCERS, "shards", "dataset", "library", "cli")),
        (),
    ),
    "storage (shards/) imports no producer (body, randomize, render, adt, builtin, importers, scene_mesh)": (
        ("simxr_data.shards",),
        tuple(f"simxr_data.{m}" for m in PRODUCERS),
        (),
    ),
    "no library module imports a command-line shell": (
        ("simxr_data", "simxr_bench"),
        ("simxr_data.cli", "simxr_bench.commands", "simxr_bench.cli"),
        ("simxr_data.cli", "simxr_data.__main__", "simxr_bench.commands", "simxr_bench.cli", "simxr_bench.__main__"),
    ),
    "the methods (policies/) import no trainer, evaluator or report": (
        ("simxr_bench.policies",),
        ("simxr_bench.train", "simxr_bench.eval", "simxr_bench.report", "simxr_bench.benchmark"),
        (),
    ),
}


@pytest.mark.parametrize("rule", list(RULES))
def test_layering_rule(rule):
    importers, forbidden, exempt = RULES[rule]
    assert _violations(importers, forbidden, exempt) == []


def test_the_checker_sees_imports():
    """The checker finds a module's relative and absolute imports (so the rules above can fail)."""
    assert "simxr_data.shards.writer" in MODULES["simxr_data.render.worker"] or any(
        n.startswith("simxr_data.shards") for n in MODULES["simxr_data.render.worker"]
    )
    assert any(n.startswith("simxr_data") for n in MODULES["simxr_bench.sensors"])
