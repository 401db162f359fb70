"""The ``agvtwin`` command as a whole: ``--help`` lists every subcommand without importing
any, each subcommand's listed help is its own, and each runs as before."""

from __future__ import annotations

import subprocess
import sys

import pytest

from agvtwin.cli import COMMANDS, load_command


@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_subcommands_listed_help_is_the_first_paragraph_of_its_own(name: str) -> None:
    command = load_command(name)
    own = " ".join((command.help or "").split("\n\n")[0].split())
    assert COMMANDS[name][2] == own
    assert command.name == name


def test_help_lists_every_subcommand_and_imports_none_of_them() -> None:
    code = ("import sys\nfrom agvtwin.cli import main\nsys.argv = ['agvtwin', '--help']\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('agvtwin.cli.')"
            " or m in ('numba', 'matplotlib', 'paho')))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"COLUMNS": "200", "PATH": ""}).stdout  # fmt: skip
    for name in COMMANDS:
        assert f" {name} " in out
    assert out.strip().splitlines()[-1] == "[]", "a subcommand's module was imported for --help"


def test_an_unknown_subcommand_is_a_usage_error() -> None:
    run = subprocess.run([sys.executable, "-m", "agvtwin", "nosuch"], capture_output=True,
                         text=True)  # fmt: skip
    assert run.returncode == 2 and "No such command" in run.stderr
