"""Compiled multibody dynamics of the link-by-link tracked vehicle.

Bodies live in arrays (one row per body, see :mod:`..bodies`); every force element is a
numba kernel vectorised over its instances; :func:`.system.advance` runs all internal
sub-steps of one communication step in a single compiled call.

Numba's on-disk cache only checks the file that defines a function, but ``advance`` inlines
the element kernels of the sibling modules and the soil/terrain kernels: the soil package's
dependency-stamped cache locator is installed for this package (before any kernel is
defined) with all those sources in the stamp, so an edit of any of them recompiles.
"""

from pathlib import Path

from ...soil._numba_cache import KERNEL_SOURCES
from ...soil._numba_cache import install as _install_stamped_cache

DYNAMICS_SOURCES = ("rigid.py", "borrow.py", *(f"detailed/dynamics/{name}.py" for name in (
    "elements", "contacts", "ground", "kinematics", "system")))

_install_stamped_cache(Path(__file__).parent, (*KERNEL_SOURCES, *DYNAMICS_SOURCES))
