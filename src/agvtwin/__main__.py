"""``python -m agvtwin``: the ``agvtwin`` command."""

from agvtwin.cli import main

main()
