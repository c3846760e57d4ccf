"""Every compiled kernel's disk cache goes stale when code it links in changes.

numba's own cache checks only the file that defines a function; the package's stamped
locator (:mod:`fmus.tracked_vehicle.soil._numba_cache`) adds the content of the files listed
for that folder. A kernel module that imports compiled code (or the types it compiles in) from
another file of the package must have that file in its stamp, or an edit there would load the
old machine code."""

from __future__ import annotations

import ast
import importlib
import types
from pathlib import Path

import pytest

import fmus.tracked_vehicle as package

PACKAGE = Path(package.__file__).parent

# module, one of its cached kernels
CACHED = [
    ("fmus.tracked_vehicle.detailed.outputs", "step_outputs"),
    ("fmus.tracked_vehicle.superelement.stepping", "step_held"),
    ("fmus.tracked_vehicle.superelement.kernel", "advance"),
    ("fmus.tracked_vehicle.detailed.dynamics.system", "advance_packed"),
    ("fmus.tracked_vehicle.detailed.dynamics.contacts", "wheel_contacts"),
    ("fmus.tracked_vehicle.soil.link_force", "link_soil_wrench"),
]


def _package_files_imported(module: types.ModuleType) -> set[str]:
    """Files of the package (relative paths) that ``module`` imports from (its relative
    imports: functions, the types they compile in, and constants, which compiled code
    freezes)."""
    path = Path(module.__file__)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.level == 0:
            continue
        base = path.parent
        for _ in range(node.level - 1):
            base = base.parent
        names = [node.module] if node.module else [a.name for a in node.names]
        for name in names:
            target = base.joinpath(*name.split("."))
            file = target / "__init__.py" if target.is_dir() else target.with_suffix(".py")
            if file.is_file():
                found.add(file.relative_to(PACKAGE).as_posix())
    return found - {path.relative_to(PACKAGE).as_posix()}


@pytest.mark.parametrize(("module_name", "kernel"), CACHED)
def test_a_kernels_stamp_covers_the_package_files_its_module_imports(module_name, kernel):
    module = importlib.import_module(module_name)
    locator = getattr(module, kernel)._cache._impl.locator
    assert type(locator).__name__ == "PackageStampedLocator"
    imported = _package_files_imported(module) - {"soil/_numba_cache.py"}
    assert imported, module_name  # each of these modules takes code from others
    missing = imported - set(locator._stamped_sources)
    assert not missing, f"{module_name}: its kernels' stamp lacks {sorted(missing)}"
