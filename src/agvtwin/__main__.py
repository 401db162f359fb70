"""``python -m agvtwin`` runs the command-line interface."""

from agvtwin.cli import main

main()
