"""Connected components of the free zones: parts of the floor an AGV cannot leave."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

_FOUR_NEIGHBOURS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


@dataclass(frozen=True, eq=False)
class Components:
    """Labels of the connected components of free zones (4-connected, as in H).

    Attributes:
        labels: ``(n, m)`` int32 array, 0 for zones that are not free, else 1..count in
            row-major order of each component's first zone.
        sizes: zones per component; ``sizes[c - 1]`` is the size of component ``c``.
    """

    labels: NDArray[np.int32]
    sizes: NDArray[np.int64]

    @property
    def count(self) -> int:
        """Number of components."""
        return int(self.sizes.size)

    @property
    def largest(self) -> int:
        """Label of the biggest component (the first of them on a tie); 0 when there is none."""
        return int(np.argmax(self.sizes)) + 1 if self.sizes.size else 0


def components(free: NDArray[np.bool_]) -> Components:
    """Label the 4-connected components of a free-zone mask."""
    labels, count = ndimage.label(free, structure=_FOUR_NEIGHBOURS)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    return Components(labels.astype(np.int32), sizes.astype(np.int64))


def keep_largest(free: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """The free mask with every zone outside the largest component marked not free."""
    comps = components(free)
    if comps.count <= 1:
        return free
    return np.asarray(comps.labels == comps.largest, dtype=np.bool_)
