"""The command line's root: version, help, and errors as one paragraph without traceback."""

from __future__ import annotations

import subprocess
import sys

from cosim import __version__
from cosim.cli import main


def test_version_prints_package_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"cosim {__version__}"


def test_no_arguments_shows_help_and_fails():
    proc = subprocess.run(
        [sys.executable, "-m", "cosim"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode != 0
    assert "Usage" in proc.stdout + proc.stderr


def test_unknown_command_is_a_usage_error_not_a_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "no-such-command"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr


def test_the_command_line_sees_the_width_of_the_moment_it_prints(capsys, monkeypatch) -> None:
    # a console made at import would keep the width of whichever test imported it first
    from cosim.cli import main
    from fmus.tracked_vehicle.soil import soil_names

    def sources_below_the_table(columns: str) -> bool:
        monkeypatch.setenv("COLUMNS", columns)
        assert main(["list", "soils"]) == 0
        lines = capsys.readouterr().out.splitlines()
        return any(line.startswith(f"{name}: ") for line in lines for name in soil_names())

    assert sources_below_the_table("80")  # a narrow terminal: sources below
    assert not sources_below_the_table("200")  # a wide one: sources in the table
    assert sources_below_the_table("80")
