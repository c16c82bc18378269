"""The package's layers: every import (including those inside functions) points down, and there is no cycle."""
import ast
import pathlib

import walkover

ROOT = pathlib.Path(walkover.__file__).parent
# bottom to top; a module may import its own layer or any layer below it
LAYERS = ["_version", "common", "mjcf", "theory", "gait", "synthesis", "physics", "validation", "recording", "workflows",
          "cli", "api", "__main__", "__init__"]


def _modules():
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        yield f, ".".join(["walkover", *parts]).removesuffix(".__init__"), parts[0]


def _imports(path: pathlib.Path, module: str):
    """Every walkover module this file imports, anywhere in it (absolute or relative)."""
    package = module.split(".")[:-1] if not path.name == "__init__.py" else module.split(".")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - node.level + 1]) if node.level else ""
            name = ".".join(x for x in (base, node.module or "") if x) if node.level else node.module or ""
            yield name
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names)


def _layer(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "walkover":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_import_points_down_or_sideways():
    upward = []
    for path, module, layer in _modules():
        for target in _imports(path, module):
            t = _layer(target)
            if t is not None and LAYERS.index(t) > LAYERS.index(layer):
                upward.append(f"{module} -> {target}")
    assert not upward, "imports pointing up a layer: " + "; ".join(upward)


def test_no_import_cycle():
    modules = {module: path for path, module, _ in _modules()}
    edges = {m: {t for t in _imports(p, m) if t in modules and t != m} for m, p in modules.items()}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for t in edges[m]:
            if state.get(t) == "open":
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t, stack + [t])
        state[m] = "done"

    for m in sorted(modules):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles: " + "; ".join(cycles)


def test_the_walk_sees_imports_inside_functions():
    """The test above must not be blind: a function-level import is among the edges it reads."""
    path = ROOT / "cli" / "synth.py"
    assert "walkover.synthesis.synthesize" in set(_imports(path, "walkover.cli.synth"))


def test_the_wheel_lists_every_subpackage():
    """pyproject's explicit package list (needed to map mjcf/ into the wheel) must name every folder."""
    import tomllib

    repo = pathlib.Path(__file__).resolve().parents[1]  # the checkout, also when walkover is installed as a wheel
    listed = set(tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    src = repo / "walkover"
    folders = {".".join(["walkover", *f.parent.relative_to(src).parts]) for f in src.rglob("__init__.py")}
    folders |= {"walkover.mjcf"}  # mjcf/ at the top, mapped into the package by pyproject's package-dir
    assert folders - listed == set(), "subpackages missing from pyproject's packages"
