"""``agvtwin uml``: print the twin model's class diagram, generated from the classes."""

from __future__ import annotations

from typing import Annotated

import typer

from agvtwin.errors import ParameterError
from agvtwin.twin.uml import FORMATS, class_diagram


def uml_command(
    fmt: Annotated[
        str, typer.Option("--format", help=f"Diagram language: {', '.join(FORMATS)}.")
    ] = "mermaid",
) -> None:
    """Print the class diagram of the digital twin's model (the paper's Fig. 1)."""
    if fmt not in FORMATS:
        raise ParameterError(f"unknown --format {fmt!r}; choose {', '.join(FORMATS)}")
    print(class_diagram(fmt), end="")
