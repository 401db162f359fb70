"""H of eq. (1) as CSR arrays, by two numba kernels: for floors of millions of zones, where
they are several times faster than numpy (:func:`agvtwin.floor.graph.build_graph` picks)."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


def adjacency_arrays(
    free: NDArray[np.bool_], wait: float
) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int32]]:
    """H's CSR arrays (data, indices, indptr) for the free-zone mask ``free``."""
    n, m = free.shape
    # The arrays are allocated here, not inside the kernels: numpy asks the kernel for huge
    # pages for large arrays, which makes first-touch page faults several times cheaper.
    self_loop = wait != 0
    indptr = np.empty(n * m + 1, dtype=np.int32)
    _eq1_row_counts(free, self_loop, indptr)
    indices = np.empty(int(indptr[-1]), dtype=np.int32)
    data = np.ones(int(indptr[-1]), dtype=np.float64)
    _eq1_fill(free, float(wait), self_loop, indptr, indices, data)
    return data, indices, indptr


@njit(cache=True)
def _eq1_row_counts(free: NDArray[np.bool_], self_loop: bool, indptr: NDArray[np.int32]) -> None:
    """First pass: ``indptr`` of H, from the number of entries of every row."""
    n, m = free.shape
    indptr[0] = 0
    for a in range(n):
        for b in range(m):
            count = 0
            if free[a, b]:
                count = 1 if self_loop else 0
                count += a > 0 and free[a - 1, b]
                count += b > 0 and free[a, b - 1]
                count += b + 1 < m and free[a, b + 1]
                count += a + 1 < n and free[a + 1, b]
            indptr[a * m + b + 1] = indptr[a * m + b] + count


@njit(cache=True)
def _eq1_fill(
    free: NDArray[np.bool_],
    wait: float,
    self_loop: bool,
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
) -> None:
    """Second pass: each row's columns in ascending order, up (i-m), left (i-1), self (i),
    right (i+1), down (i+m), so the CSR arrays come out sorted; ``data`` is 1 but W on the
    diagonal."""
    n, m = free.shape
    for a in range(n):
        for b in range(m):
            if not free[a, b]:
                continue
            i = a * m + b
            p = indptr[i]
            if a > 0 and free[a - 1, b]:
                indices[p] = i - m
                p += 1
            if b > 0 and free[a, b - 1]:
                indices[p] = i - 1
                p += 1
            if self_loop:
                indices[p] = i
                data[p] = wait
                p += 1
            if b + 1 < m and free[a, b + 1]:
                indices[p] = i + 1
                p += 1
            if a + 1 < n and free[a + 1, b]:
                indices[p] = i + m
