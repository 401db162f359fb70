"""A description of the machine a benchmark ran on, printed and stored with its figures."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import scipy


def machine_info() -> dict[str, str | int]:
    """CPU model, core count, memory, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    memory = ""
    meminfo = Path("/proc/meminfo")
    if meminfo.is_file():
        kib = int(meminfo.read_text().split()[1])
        memory = f"{kib / 2**20:.0f} GiB"
    return {
        "cpu": cpu,
        "cores": os.cpu_count() or 0,
        "memory": memory,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def describe_machine() -> str:
    """One line naming the machine."""
    m = machine_info()
    return (
        f"{m['cpu']}, {m['cores']} cores, {m['memory']}; Python {m['python']}, "
        f"numpy {m['numpy']}, scipy {m['scipy']}"
    )
