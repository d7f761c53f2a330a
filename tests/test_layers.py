"""The package's layers: every import points down, and no module imports itself back.

The imports are read from the source with `ast`, those inside functions
included; the layer of each module is the table below.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "rne"

#: Layer of each module or package, lowest first.  A module may import from
#: its own layer or below.
LAYERS = [
    ("math", ["rne._typing", "rne._vec", "rne.inertia", "rne.numbers"]),
    ("model", ["rne.model", "rne._checks", "rne._dask", "rne.reduce", "rne.transform"]),
    ("algorithms", ["rne.algorithms"]),
    ("builders", ["rne.urdf", "rne.models"]),
    ("codegen", ["rne.codegen"]),
    ("engine", ["rne.engine"]),
    ("api", ["rne.dynamics", "rne.kinematics", "rne.cartesian", "rne.derivatives", "rne.identification"]),
    ("simulation", ["rne.simulation"]),
    ("runtime", ["rne.runtime", "rne.jit"]),
    ("applications", ["rne.symbolic", "rne.exercises", "rne.plot", "rne.view", "rne.cli", "rne.distributed", "rne"]),
]

#: The one upward reference: the builders' shortcuts on the model class.
ALLOWED = {("rne.model.record", "rne.urdf")}


def modules():
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def layer(module):
    best = None
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and (best is None or len(p) > len(best[1])):
                best = (k, p)
    assert best is not None, f"{module} is in no layer of the table"
    return best[0]


def imports(name, path, known):
    """The rne modules ``name`` imports (anywhere in the file but under ``if TYPE_CHECKING:``, which never runs)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for node in ast.walk(tree)
                   if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
                   for stmt in node.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "rne")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "rne":
                continue
            for alias in node.names:               # `from . import inertia` imports a module
                sub = f"{target}.{alias.name}"
                out.add(sub if sub in known else target)
    out.discard(name)
    return out


def graph():
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def test_every_module_has_a_layer():
    for name in modules():
        layer(name)


def test_imports_point_down():
    bad = []
    for name, targets in graph().items():
        for t in targets:
            if layer(t) > layer(name) and (name, t) not in ALLOWED:
                bad.append(f"{name} ({LAYERS[layer(name)][0]}) imports {t} ({LAYERS[layer(t)][0]})")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_no_import_cycles():
    g = {name: {t for t in targets if (name, t) not in ALLOWED} for name, targets in graph().items()}
    # packages import their submodules and are imported by them through their __init__: a package
    # and its own submodules are one node for this check only when the submodule imports the package
    state, cycle = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(g.get(node, ())):
            if nxt.startswith(node + "."):             # a package importing its own submodule
                continue
            if state.get(nxt) == "open":
                cycle.append(stack[stack.index(nxt):] + [nxt] if nxt in stack else [node, nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(g):
        if node not in state:
            visit(node, [node])
    assert not cycle, "import cycles: " + "; ".join(" -> ".join(c) for c in cycle)


@pytest.mark.parametrize("module", ["rne.numbers", "rne.model", "rne.algorithms", "rne.dynamics"])
def test_core_imports_no_optional_dependency(module):
    import subprocess
    import sys

    code = (f"import sys, {module}; bad = [m for m in ('sympy', 'pinocchio', 'matplotlib', 'numba', 'dask') "
            "if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT.parent, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
