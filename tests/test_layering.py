"""The floors of docs/ARCHITECTURE.md ("Floors"), checked on the source of both packages.

Every import a module runs counts, at the top of the file or inside a function, resolved to the
package module it names (``from pkg import mod`` names ``pkg.mod``); imports under
``if TYPE_CHECKING:`` only name types and do not count. The rules:

1. every module stands on one floor of :data:`FLOORS` (the longest prefix that names it), and
   every prefix there names a module;
2. an import reaches the importer's own floor or one below it, never one above;
3. no modules import each other in a circle (a cycle between files, imports inside functions included);
4. the modules of :data:`KEPT_APART` share a floor and import neither the other;
5. no library module imports a command-line shell (:data:`SHELLS`);
6. imports of the project's own modules sit at the top of the file: at most
   :data:`MAX_IN_FUNCTION` import statements inside functions in both packages together;
7. inside a function only a third-party library is imported, and only an optional one
   (:data:`OPTIONAL`) or a heavy one kept off the command lines' start-up (:data:`HEAVY`).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("simxr_data", "simxr_bench")

#: bottom to top: (floor, the modules and folders on it)
FLOORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "data leaves",
        tuple(
            f"simxr_data.{m}"
            for m in (
                "errors",
                "atomic",
                "randomness",
                "rotations",
                "skeleton",
                "cameras",
                "frame_records",
                "timing",
                "signals",
                "locking",
            )
        ),
    ),
    (
        "motion and rigs",
        tuple(f"simxr_data.{m}" for m in ("motion", "feasibility", "quality", "library", "rig", "pool", "ray_pool")),
    ),
    ("storage", ("simxr_data.shards", "simxr_data.dataset", "simxr_data")),  # simxr_data: its lazy `Dataset`
    ("motion producers", ("simxr_data.builtin", "simxr_data.importers")),
    ("bodies", ("simxr_data.body",)),
    ("scenes", ("simxr_data.scene", "simxr_data.scene_mesh")),
    ("randomiser", ("simxr_data.randomize",)),
    ("renderer", ("simxr_data.render",)),
    ("real recordings", ("simxr_data.adt", "simxr_data.realism")),
    ("data commands", ("simxr_data.cli", "simxr_data.__main__")),
    ("bench base", ("simxr_bench", "simxr_bench.gl", "simxr_bench.layers", "simxr_bench.checkpoint")),
    ("simulation", ("simxr_bench.sim", "simxr_bench.video")),
    # the sequence sampler imports nothing of the project; the teachers' trainers and DAgger draw with it
    ("teachers", ("simxr_bench.teachers", "simxr_bench.rollout.sampler")),
    ("sensors", ("simxr_bench.sensors", "simxr_bench.policies.base")),
    ("methods", ("simxr_bench.policies",)),
    ("rollout", ("simxr_bench.rollout", "simxr_bench.metrics")),
    ("train and eval", ("simxr_bench.train", "simxr_bench.eval", "simxr_bench.realdata")),
    ("report and benchmark", ("simxr_bench.report", "simxr_bench.benchmark")),
    ("bench commands", ("simxr_bench.commands", "simxr_bench.cli", "simxr_bench.__main__")),
)

#: modules of one floor that import neither the other
KEPT_APART: tuple[tuple[str, str], ...] = (("simxr_bench.train", "simxr_bench.eval"),)

#: the command-line shells: only they (and the package's ``__main__``) import them
SHELLS = ("simxr_data.cli", "simxr_data.__main__", "simxr_bench.commands", "simxr_bench.cli", "simxr_bench.__main__")

MAX_IN_FUNCTION = 15

#: optional libraries (pyproject's extras; imageio-ffmpeg: ffmpeg where the system has none)
OPTIONAL = ("ray", "mujoco_warp", "warp", "projectaria_tools", "smplx", "imageio_ffmpeg")
#: heavy libraries imported where they are used, so that a command line starts without them
#: (roma and anny import torch; trimesh takes about 1 s)
HEAVY = ("torch", "roma", "anny", "OpenGL", "pyrender", "matplotlib", "trimesh")


@dataclass(frozen=True)
class Import:
    """One import statement's target: ``name`` (a project module, or a library's top-level name)."""

    module: str
    name: str
    line: int
    in_function: bool


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(module: str, source: str, is_package: bool, known: set[str]) -> list[Import]:
    """The imports ``module`` runs (module doc): a project name resolves to the module in ``known``
    it names (``from a import b``: ``a.b`` where that is a module, else ``a``), one entry per module
    a statement names."""
    package = module if is_package else module.rpartition(".")[0]
    found: list[Import] = []

    def add(names: set[str], node: ast.stmt, in_function: bool) -> None:
        found.extend(Import(module, n, node.lineno, in_function) for n in sorted(names))

    def visit(node: ast.AST, in_function: bool) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child, in_function)
            return
        in_function = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        if isinstance(node, ast.Import):
            add({alias.name for alias in node.names}, node, in_function)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.split(".")[0] in PACKAGES:
                add(
                    {f"{name}.{a.name}" if f"{name}.{a.name}" in known else name for a in node.names}, node, in_function
                )
            else:
                add({name}, node, in_function)
        for child in ast.iter_child_nodes(node):
            visit(child, in_function)

    visit(ast.parse(source, module), False)
    return found


def _project(name: str) -> bool:
    return name.split(".")[0] in PACKAGES


def _read_tree() -> dict[str, list[Import]]:
    paths = {module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))}
    known = set(paths)
    return {m: imports_of(m, p.read_text(), p.name == "__init__.py", known) for m, p in paths.items()}


IMPORTS = _read_tree()
EDGES = {m: sorted({i.name for i in imps if _project(i.name) and i.name != m}) for m, imps in IMPORTS.items()}


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def floor_of(module: str) -> int | None:
    """The index in :data:`FLOORS` of ``module``'s floor (its longest matching prefix); None: none."""
    best, depth = None, -1
    for index, (_, prefixes) in enumerate(FLOORS):
        for prefix in prefixes:
            if _under(module, prefix) and prefix.count(".") > depth:
                best, depth = index, prefix.count(".")
    return best


def up_imports(edges: dict[str, list[str]]) -> list[str]:
    return sorted(
        f"{m} ({FLOORS[floor_of(m)][0]}) imports {n} ({FLOORS[floor_of(n)][0]})"
        for m, names in edges.items()
        for n in names
        if floor_of(n) is not None and floor_of(m) is not None and floor_of(n) > floor_of(m)
    )


def cycles(edges: dict[str, list[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    return sorted(found)


def in_function_project_imports(imports: dict[str, list[Import]]) -> list[str]:
    """One line per import statement of a project module inside a function."""
    places = {(i.module, i.line) for imps in imports.values() for i in imps if i.in_function and _project(i.name)}
    return [f"{module}:{line}" for module, line in sorted(places)]


def _listed(lines: list) -> str:
    return "\n" + "\n".join(map(str, lines))


def test_every_module_stands_on_a_floor():
    homeless = [m for m in IMPORTS if floor_of(m) is None]
    assert not homeless, f"modules on no floor:{_listed(homeless)}"
    stale = [p for _, prefixes in FLOORS for p in prefixes if not any(_under(m, p) for m in IMPORTS)]
    assert not stale, f"FLOORS names modules that do not exist:{_listed(stale)}"


def test_no_import_runs_up_a_floor():
    up = up_imports(EDGES)
    assert not up, f"imports up a floor:{_listed(up)}"


def test_no_modules_import_each_other_in_a_circle():
    circles = cycles(EDGES)
    assert not circles, f"modules importing each other in a circle:{_listed(circles)}"


def test_modules_kept_apart_import_neither_the_other():
    for a, b in KEPT_APART:
        assert floor_of(a) == floor_of(b)
        crossing = sorted(
            f"{m} imports {n}"
            for m, names in EDGES.items()
            for n in names
            if (_under(m, a) and _under(n, b)) or (_under(m, b) and _under(n, a))
        )
        assert not crossing, f"{a} and {b} are kept apart:{_listed(crossing)}"


def test_no_library_module_imports_a_command_line_shell():
    shell = [
        f"{m} imports {n}"
        for m, names in EDGES.items()
        if not any(_under(m, s) for s in SHELLS)
        for n in names
        if any(_under(n, s) for s in SHELLS)
    ]
    assert not shell, f"library modules importing a command line:{_listed(shell)}"


def test_project_imports_sit_at_the_top_of_the_file():
    inside = in_function_project_imports(IMPORTS)
    assert len(inside) <= MAX_IN_FUNCTION, (
        f"{len(inside)} in-function imports of the project's own modules (at most {MAX_IN_FUNCTION}):{_listed(inside)}"
    )


def test_functions_import_only_optional_or_heavy_libraries():
    allowed = OPTIONAL + HEAVY
    other = sorted(
        f"{i.module}:{i.line} imports {i.name}"
        for imps in IMPORTS.values()
        for i in imps
        if i.in_function and not _project(i.name) and i.name.split(".")[0] not in allowed
    )
    assert not other, f"in-function imports of neither an optional nor a heavy library:{_listed(other)}"


def test_the_checker_sees_imports_and_breaks():
    """The checker finds relative, absolute and in-function imports, skips TYPE_CHECKING ones, and
    each rule fails on a tree that breaks it (so the tests above can fail)."""
    known = {"simxr_data.render.scene_gl", "simxr_data.render.worker", "simxr_data.randomize.noise"}
    source = (
        "from typing import TYPE_CHECKING\n"
        "from . import scene_gl\n"
        "from simxr_data.randomize import noise\n"
        "if TYPE_CHECKING:\n    from .worker import Worker\n"
        "def f():\n    import shlex\n    from ..skeleton import PARENTS\n"
    )
    found = {(i.name, i.in_function) for i in imports_of("simxr_data.render.backend", source, False, known)}
    assert found == {
        ("typing", False),
        ("simxr_data.render.scene_gl", False),
        ("simxr_data.randomize.noise", False),
        ("shlex", True),
        ("simxr_data.skeleton", True),
    }
    looped = {
        "simxr_data.body.model": ["simxr_data.body.skinning"],
        "simxr_data.body.skinning": ["simxr_data.body.model"],
    }
    assert cycles(looped) == [["simxr_data.body.model", "simxr_data.body.skinning"]]
    assert up_imports({"simxr_data.randomize.room": ["simxr_data.render.room"]}) != []
    assert up_imports({"simxr_data.render.room": ["simxr_data.randomize.room"]}) == []
    assert any(i.name.startswith("simxr_data.shards") for i in IMPORTS["simxr_data.render.worker"])
    assert any(i.name.startswith("simxr_data") for i in IMPORTS["simxr_bench.sensors"])
