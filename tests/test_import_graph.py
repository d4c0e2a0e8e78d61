"""The import graph points one way (docs/design.md, "Import rules")."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(package: str) -> dict[str, set[str]]:
    """Every module of ``package`` -> the top-level-qualified names it imports (at any depth)."""
    out = {}
    for path in (ROOT / package.replace(".", "/")).rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        out[str(path.relative_to(ROOT))] = names
    return out


def _offending(package: str, forbidden: tuple[str, ...]) -> dict[str, list[str]]:
    return {mod: sorted(n for n in names if n.split(".")[0] in forbidden or n.startswith(forbidden))
            for mod, names in _imports(package).items()
            if any(n.split(".")[0] in forbidden or n.startswith(forbidden) for n in names)}


@pytest.mark.parametrize("package", ["analysis", "runlog"])
def test_analysis_and_runlog_never_import_torch_or_pvp_hitl(package):
    assert _offending(package, ("torch", "pvp_hitl", "human_models")) == {}


def test_human_models_imports_only_itself_runlog_and_libraries():
    assert _offending("human_models", ("torch", "pvp_hitl", "analysis")) == {}


def test_learners_never_import_the_run_loop_or_sweeps():
    assert _offending("pvp_hitl.learners", ("pvp_hitl.run", "pvp_hitl.sweeps", "pvp_hitl.cli")) == {}


def test_config_sits_at_the_bottom_of_pvp_hitl():
    """config imports nothing of pvp_hitl but its reader of TOML tables, which imports nothing of pvp_hitl."""
    modules = _imports("pvp_hitl")
    assert [n for n in modules["pvp_hitl/config.py"] if n.startswith("pvp_hitl")] == ["pvp_hitl.config_tables"]
    assert not [n for n in modules["pvp_hitl/config_tables.py"] if n.startswith("pvp_hitl")]


def test_variants_do_not_import_the_registry_or_a_learner():
    imported = _imports("pvp_hitl.learners")["pvp_hitl/learners/variants.py"]
    assert not [n for n in imported if n.startswith("pvp_hitl.learners")]


def test_importing_analysis_and_runlog_loads_no_torch_at_run_time():
    code = "import sys, analysis, analysis.bound, analysis.plots, runlog.steplog, runlog.atomic; " \
           "print(sorted(m for m in ('torch', 'pvp_hitl') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_the_training_loop_probes_nothing():
    """The contracts are Protocols with defaults (learners/base.py, human_models/protocol.py): no hasattr/getattr."""
    for path in ("pvp_hitl/run/trainer.py", "pvp_hitl/envs/novice_env.py", "pvp_hitl/run/checkpoint.py"):
        text = (ROOT / path).read_text()
        assert "hasattr(" not in text and "getattr(" not in text, path


def _modules(package: str) -> list[str]:
    base = ROOT / package.replace(".", "/")
    return sorted(".".join(p.relative_to(ROOT).with_suffix("").parts) for p in base.rglob("*.py")
                  if p.name != "__main__.py" and "devices" not in p.parts)  # devices: pygame, a person's machine


def test_every_module_the_design_calls_torch_free_loads_no_torch():
    """docs/design.md, "Import rules": pvp_hitl, its envs and tasks, the CLI, human_models, analysis, runlog and the
    sweep spec, driver and report import no torch (every module of the torch-free packages, imported in turn in one
    process: the first that brings torch in is named)."""
    names = [*_modules("analysis"), *_modules("runlog"), *_modules("human_models"), *_modules("pvp_hitl.envs"),
             "pvp_hitl", "pvp_hitl.tasks", "pvp_hitl.cli", "pvp_hitl.config", "pvp_hitl.validation",
             "pvp_hitl.sweeps.spec", "pvp_hitl.sweeps.driver", "pvp_hitl.sweeps.report"]
    code = ("import importlib, sys\nfor name in sys.argv[1:]:\n    importlib.import_module(name)\n"
            "    if 'torch' in sys.modules:\n        print(name)\n        break\n")
    out = subprocess.run([sys.executable, "-c", code, *[n.removesuffix(".__init__") for n in names]],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == ""  # the first module whose import brought torch in
