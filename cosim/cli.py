"""The ``cosim`` command line: one Typer app, sub-commands registered by their modules.

Errors from our own layers are printed as one paragraph with a non-zero exit, never as a
traceback.
"""

from __future__ import annotations

import sys
from importlib import import_module

import typer
from rich.markup import escape

from . import __version__
from .commands.console import LazyConsole

app = typer.Typer(
    name="cosim",
    help="Co-simulation of off-road tracked vehicles.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
list_app = typer.Typer(help="List what is available (soils, terrains, power trains, scenarios).")
app.add_typer(list_app, name="list")

# Each module defines ``register(app, list_app)``; a missing module is skipped so that the
# command line works while sub-packages are being built.
_COMMAND_MODULES = (
    "cosim.commands.soil",
    "cosim.commands.rig",
    "cosim.commands.terrain",
    "cosim.commands.powertrain",
    "cosim.commands.fmu",
    "cosim.commands.run",
    "cosim.commands.sweep",
    "cosim.commands.paper",
    "cosim.commands.replay",
)

_err = LazyConsole(stderr=True)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"cosim {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Co-simulation of off-road tracked vehicles."""


_registered: list[str] = []


def _register_commands() -> None:
    """Add every sub-command once (``main`` may be called more than once in a process)."""
    if _registered:
        return
    for name in _COMMAND_MODULES:
        try:
            module = import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(app, list_app)
        _registered.append(name)


def _user_errors() -> tuple[type[BaseException], ...]:
    from fmus.tracked_vehicle.errors import TrackedVehicleError

    from .errors import CosimError

    errors: list[type[BaseException]] = [CosimError, TrackedVehicleError, FileNotFoundError]
    try:
        from powertrain.errors import PowertrainError

        errors.append(PowertrainError)
    except ModuleNotFoundError:
        pass
    return tuple(errors)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.
    """
    _register_commands()
    try:
        app(args=argv if argv is not None else sys.argv[1:], prog_name="cosim")
    except SystemExit as exc:  # Typer's own exits (help, usage errors) keep their code
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    except _user_errors() as exc:  # one paragraph, no traceback
        _err.print(f"[bold red]error:[/] {escape(str(exc))}")  # '[dampers]' is text here
        return 2
    except KeyboardInterrupt:
        _err.print("Interrupted.")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
