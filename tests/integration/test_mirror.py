"""The tests mirror the source tree (issue 32): every module with logic in the packages below has
``tests/<path>/test_<module>.py``. ``__init__.py`` and ``__main__.py`` are not counted (they are tested through
their package). A private module's leading underscores are not part of its mirror's name
(``paper_figures/_common.py``: ``tests/paper_figures/test_common.py``), so no two modules of a package may differ only
by them. Run as a script for the count, by package:

    PYTHONPATH=$PWD python tests/integration/test_mirror.py
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("pvp_hitl", "human_models", "analysis", "runlog", "paper_figures")

#: Modules without logic of their own, so without a mirror, and why.
NO_LOGIC: dict[str, str] = {
    "pvp_hitl/sweeps/forkserver_guard.py": "one call at import in the sweep's fork server (orphans.die_with_parent)",
}

#: Modules with logic whose mirror is still to be written: this list only shrinks (a module added to the tree
#: comes with its mirror). Empty since issue 32's last mirrors.
UNMIRRORED: frozenset[str] = frozenset()


def modules() -> list[str]:
    """The source modules counted, as paths relative to the root."""
    return sorted(p.relative_to(ROOT).as_posix() for package in PACKAGES for p in (ROOT / package).rglob("*.py")
                  if p.name not in ("__init__.py", "__main__.py"))


def mirror(module: str) -> Path:
    """``tests/<path>/test_<module>.py`` of ``module`` (a path relative to the root), the module's leading
    underscores dropped (``_common.py``: ``test_common.py``)."""
    path = Path(module)
    return ROOT / "tests" / path.parent / f"test_{path.name.lstrip('_')}"


def without_mirror() -> list[str]:
    return [m for m in modules() if not mirror(m).exists()]


def test_every_module_with_logic_has_its_mirror_test_file():
    missing = sorted(set(without_mirror()) - NO_LOGIC.keys() - UNMIRRORED)
    assert not missing, f"modules without tests/<path>/test_<module>.py: {missing}"


def test_the_lists_of_exceptions_name_only_existing_modules_that_still_lack_a_mirror():
    present = set(modules())
    stale = sorted(m for m in NO_LOGIC.keys() | UNMIRRORED if m not in present or mirror(m).exists())
    assert not stale, f"take these off NO_LOGIC/UNMIRRORED (gone, or mirrored now): {stale}"


def test_mirror_maps_a_module_to_its_test_file_beside_the_same_package_path():
    assert mirror("pvp_hitl/run/trainer.py") == ROOT / "tests/pvp_hitl/run/test_trainer.py"
    assert mirror("runlog/atomic.py") == ROOT / "tests/runlog/test_atomic.py"
    assert "pvp_hitl/run/trainer.py" in modules() and "pvp_hitl/__init__.py" not in modules()
    assert mirror("paper_figures/_common.py") == ROOT / "tests/paper_figures/test_common.py"


def test_no_two_modules_share_a_mirror():
    seen: dict[Path, str] = {}
    for m in modules():
        assert mirror(m) not in seen, f"{m} and {seen[mirror(m)]} would share {mirror(m)}"
        seen[mirror(m)] = m


if __name__ == "__main__":
    missing = set(without_mirror())
    total = done = 0
    for package in PACKAGES:
        ms = [m for m in modules() if m.split("/")[0] == package]
        n = sum(m not in missing for m in ms)
        total, done = total + len(ms), done + n
        print(f"{package:14s} {n:3d} of {len(ms):3d}")
    print(f"{'all':14s} {done:3d} of {total:3d} modules have tests/<path>/test_<module>.py "
          f"({len(missing & NO_LOGIC.keys())} more without logic)")
    for m in sorted(missing - NO_LOGIC.keys()):
        print("  no mirror:", m)
