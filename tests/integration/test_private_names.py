"""No module of ours reaches into another module's private names (issue #32): a name with one leading underscore
belongs to the module that defines it; another module uses what it makes public. Private names of libraries (torch's
kernels, MetaDrive's and highway-env's internals that the fast paths replace) are not ours and not counted."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("pvp_hitl", "human_models", "analysis", "runlog")


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _defined(tree: ast.AST) -> set[str]:
    """The private names a module defines: functions, classes, assigned names and attributes, registered buffers."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "register_buffer" and node.args and \
                isinstance(node.args[0], ast.Constant):
            names.add(node.args[0].value)
    return {n for n in names if isinstance(n, str) and _private(n)}


def _own(node: ast.expr) -> bool:
    """``self``, ``cls`` or ``super()``: the object's own names."""
    return (isinstance(node, ast.Name) and node.id in ("self", "cls")) or \
        (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "super")


def _reached(tree: ast.AST) -> list[tuple[int, str]]:
    """The private names a module reads off other objects or modules: ``obj._name``, ``getattr(obj, "_name")`` and
    ``from pvp_hitl... import _name``."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in PACKAGES:
            out += [(node.lineno, a.name) for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Attribute) and _private(node.attr) and not _own(node.value):
            out.append((node.lineno, node.attr))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "getattr" and \
                len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and \
                isinstance(node.args[1].value, str) and _private(node.args[1].value) and not _own(node.args[0]):
            out.append((node.lineno, node.args[1].value))
    return out


def cross_module_private_uses() -> list[str]:
    """``path:line name`` for every private name a module reads that another module of ours defines."""
    trees = {path: ast.parse(path.read_text()) for pkg in PACKAGES for path in sorted((ROOT / pkg).rglob("*.py"))}
    defined = {path: _defined(tree) for path, tree in trees.items()}
    ours = set().union(*defined.values())
    return [f"{path.relative_to(ROOT)}:{line} {name}" for path, tree in trees.items()
            for line, name in _reached(tree) if name in ours and name not in defined[path]]


def test_no_module_uses_another_modules_private_names():
    assert cross_module_private_uses() == []


def test_the_check_sees_a_private_call_across_modules(tmp_path):
    a = ast.parse("class T:\n    def _open(self):\n        self._log = 1\n")
    b = ast.parse("from pvp_hitl.run.trainer import _T\n"
                  "def drive(t):\n    t._open()\n    return t._log, getattr(t, '_log')\n")
    assert _defined(a) == {"_open", "_log"} and sorted(n for _, n in _reached(b)) == ["_T", "_log", "_log", "_open"]
    assert _reached(ast.parse("class U(T):\n    def f(self):\n        return super()._open(), self._log\n")) == []
