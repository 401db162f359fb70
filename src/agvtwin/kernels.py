"""Compile every numba kernel of the planners, the simulation and the floor model ahead of
the first command that needs it (``python -m agvtwin.kernels``; ``scripts/setup`` runs it).

numba compiles a kernel on its first call and keeps the machine code in its cache
(``__pycache__`` beside the module); without this, the first ``agvtwin plan`` after an
install spends about a minute compiling LaCAM's kernels before it plans.
"""

from __future__ import annotations

import time

import numpy as np


def compile_all() -> float:
    """Compile (or load from the cache) the kernels; returns the seconds it took."""
    from agvtwin.bench.sim import warm_up
    from agvtwin.floor.eq1 import adjacency_arrays
    from agvtwin.planning.api import compile_kernels

    t0 = time.perf_counter()
    compile_kernels()  # every one-shot planner (LaCAM, PIBT, space-time A*, the paper's)
    warm_up()  # the simulation: EPIBT, the safety stop, distance tables
    adjacency_arrays(np.ones((2, 2), dtype=np.bool_), 1.0)  # H of large floors
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"agvtwin: numba kernels compiled or loaded in {compile_all():.1f} s")
