"""The command line's rich consoles, made afresh at each use.

A console made at import would keep the width, colour and stream of that moment: a terminal
resized since, a ``COLUMNS`` set later, or an output captured later (tests, notebooks) would not
be seen. Making one per call costs a few tens of microseconds, nothing beside a command's work.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console


class LazyConsole:
    """A rich console with fixed options, built at each call from the current environment.

    Parameters
    ----------
    **options
        Keyword options of :class:`rich.console.Console` (``stderr``, ``soft_wrap``, ...).
    """

    def __init__(self, **options: Any) -> None:
        self._options = {"highlight": False, **options}

    def now(self) -> Console:
        """The console as the environment stands now."""
        return Console(**self._options)

    def print(self, *objects: Any, **kwargs: Any) -> None:
        """Print as :meth:`rich.console.Console.print` does."""
        self.now().print(*objects, **kwargs)

    @property
    def width(self) -> int:
        """Width of the output now [characters]."""
        return self.now().width


out = LazyConsole(soft_wrap=True)
err = LazyConsole(stderr=True, soft_wrap=True)
