"""The layout's rules, checked on the source: stdlib-only core, no cycles, the CLI on top.

import-linter (run by ``.ci/run``) enforces the layer order; these tests state the rules that
a layer contract cannot: the core imports the standard library and nothing else, and no two
modules import each other, function-level imports included.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import maggibot

PKG = Path(maggibot.__file__).resolve().parent
SKIP = {"native_src", "modelica_src", "__pycache__"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        if SKIP & set(rel.parts):
            continue
        parts = ["maggibot", *rel.with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Absolute names of every module ``name`` imports, at any depth of its code."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                mod = ".".join([*base, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            found.add(mod)
            for a in node.names:  # ``from pkg import module``
                if f"{mod}.{a.name}" in MODULES:
                    found.add(f"{mod}.{a.name}")
    return found


def test_core_imports_only_the_standard_library_and_itself() -> None:
    for name, path in MODULES.items():
        if not name.startswith("maggibot.core"):
            continue
        for mod in _imports(name, path):
            top = mod.split(".")[0]
            assert mod.startswith("maggibot.core") or top in sys.stdlib_module_names, f"{name} imports {mod}"


def test_no_import_cycles_between_modules() -> None:
    graph = {
        name: {m for m in _imports(name, path) if m in MODULES and m != name}
        for name, path in MODULES.items()
    }
    # A package's __init__ importing its own submodules is not a cycle of the code.
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in graph[node]:
            if state.get(nxt) == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for name in graph:
        if name not in state:
            visit(name, [name])


def test_no_library_module_imports_the_cli() -> None:
    for name, path in MODULES.items():
        if name.startswith("maggibot.cli") or name == "maggibot.__main__":
            continue
        bad = {m for m in _imports(name, path) if m.startswith("maggibot.cli")}
        assert not bad, f"{name} imports {bad}"


def test_package_root_holds_at_most_ten_modules() -> None:
    root = [p.name for p in PKG.glob("*.py")]
    assert len(root) <= 10, root
