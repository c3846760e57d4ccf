"""The detailed fidelity: every track link a rigid body (paper, Sect. 2).

Beneath the face :mod:`..vehicle`, beside :mod:`..superelement`; never imports either.
"""

from pathlib import Path

from ..soil._numba_cache import KERNEL_SOURCES
from ..soil._numba_cache import install as _install_stamped_cache

#: Files whose compiled code, types or constants the kernels defined directly in this folder
#: (``outputs.py``) take besides the soil's and the ground memory's (the held pack's type is
#: ``holder.py``'s): an edit of any of them recompiles those kernels (numba's own cache checks
#: only the defining file; ``dynamics/`` has its own stamp; tests/tracked_vehicle/
#: test_kernel_stamps.py checks the list against the imports).
DETAILED_SOURCES = ("rigid.py", "borrow.py", "bodies.py", "conventions.py", "ports.py",
                    "holder.py")

_install_stamped_cache(Path(__file__).parent, (*KERNEL_SOURCES, *DETAILED_SOURCES),
                       recursive=False)

from .model import DetailedVehicle, create_detailed  # noqa: E402  (after the cache locator)

__all__ = ["DetailedVehicle", "create_detailed"]
