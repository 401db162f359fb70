"""Writing the graph model in the formats other tools read.

| suffix     | what                                                                     |
|------------|--------------------------------------------------------------------------|
| `.npz`     | H as ``scipy.sparse.save_npz`` (load with ``scipy.sparse.load_npz``)      |
| `.mtx`     | H as a symmetric Matrix Market file                                      |
| `.graphml` | nodes = free zones with row, column, world x/y, component; H as edges     |
|            | (with self-loops of weight W), readable by networkx, Gephi, yEd, igraph  |
| `.json`    | the summary (as ``agvtwin floor --json``), free zones and edges           |
| `.map`     | the zone grid as a MovingAI map, one cell per zone, for any MAPF tool     |
| `.png`     | the zone grid drawn over the map                                         |
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import scipy.io
from numpy.typing import NDArray
from scipy import sparse

from agvtwin.errors import ExportError
from agvtwin.floor.model import FloorModel
from agvtwin.floor.movingai import format_movingai_map
from agvtwin.floor.render import write_png
from agvtwin.strict_json import dumps

JSON_FORMAT = "agvtwin.floor/1"


def write_npz(model: FloorModel, path: Path) -> None:
    """H as a compressed sparse ``.npz``."""
    with open(path, "wb") as f:  # a file object: save_npz would append .npz to other suffixes
        sparse.save_npz(f, sparse.csr_matrix(model.graph.H), compressed=True)


def write_mtx(model: FloorModel, path: Path) -> None:
    """H as a symmetric Matrix Market file (``scipy.io.mmread`` reads it back)."""
    s = model.summary()
    comment = (
        f"agvtwin floor graph H of eq. (1): {s['rows']}x{s['cols']} zones, "
        f"index = row*{s['cols']} + col, wait W = {s['wait']}"
    )
    scipy.io.mmwrite(
        str(path), sparse.coo_matrix(model.graph.H), comment=comment, symmetry="symmetric"
    )


@dataclass(frozen=True)
class _Table:
    """The free zones and edges of a model as arrays, in the order every export writes them."""

    index: NDArray[np.int64]
    row: NDArray[np.int64]
    col: NDArray[np.int64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    component: NDArray[np.int32]
    edges: NDArray[np.int64]
    weights: NDArray[np.float64]

    def zones(self) -> Iterator[tuple[int, int, int, float, float, int]]:
        """(index, row, col, x, y, component) of each free zone, as Python numbers."""
        columns = (self.index, self.row, self.col, self.x, self.y, self.component)
        return zip(*(c.tolist() for c in columns), strict=True)


def _table(model: FloorModel) -> _Table:
    graph = model.graph
    index = np.flatnonzero(graph.free.ravel())
    row, col = np.divmod(index, graph.shape[1])
    x, y = graph.geometry.centres(row, col)
    edges = graph.edges()
    if graph.weights is None:
        weights = np.ones(len(edges))
    else:
        weights = np.asarray(graph.weights[edges[:, 0], edges[:, 1]], dtype=np.float64).ravel()
    component = model.components.labels.ravel()[index]
    return _Table(index, row, col, x, y, component, edges, weights)


def floor_json(model: FloorModel) -> dict[str, Any]:
    """The JSON document of a floor model."""
    t = _table(model)
    doc: dict[str, Any] = {"format": JSON_FORMAT, "summary": model.summary()}
    doc["zones"] = [
        {"index": i, "row": r, "col": c, "x": round(xx, 4), "y": round(yy, 4), "component": lab}
        for i, r, c, xx, yy, lab in t.zones()
    ]
    doc["edges"] = t.edges.tolist()
    if model.graph.weights is not None:
        doc["weights"] = t.weights.tolist()
    return doc


def write_json(model: FloorModel, path: Path) -> None:
    """The floor model as JSON."""
    path.write_text(dumps(floor_json(model), separators=(",", ":")) + "\n")


def write_graphml(model: FloorModel, path: Path) -> None:
    """The graph as GraphML: free zones as nodes, H's entries as edges (self-loops carry W)."""
    graph = model.graph
    t = _table(model)
    with open(path, "w", encoding="utf-8") as f:
        f.write(
            '<?xml version="1.0" encoding="UTF-8"?>\n'
            '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">\n'
            '  <key id="row" for="node" attr.name="row" attr.type="int"/>\n'
            '  <key id="col" for="node" attr.name="col" attr.type="int"/>\n'
            '  <key id="x" for="node" attr.name="x" attr.type="double"/>\n'
            '  <key id="y" for="node" attr.name="y" attr.type="double"/>\n'
            '  <key id="component" for="node" attr.name="component" attr.type="int"/>\n'
            '  <key id="weight" for="edge" attr.name="weight" attr.type="double"/>\n'
            f'  <graph id={quoteattr(Path(model.grid.source).name)} edgedefault="undirected">\n'
        )
        f.writelines(
            f'    <node id="{i}"><data key="row">{r}</data><data key="col">{c}</data>'
            f'<data key="x">{xx:.4f}</data><data key="y">{yy:.4f}</data>'
            f'<data key="component">{lab}</data></node>\n'
            for i, r, c, xx, yy, lab in t.zones()
        )
        if graph.wait != 0:
            f.writelines(
                f'    <edge source="{i}" target="{i}"><data key="weight">{graph.wait!r}'
                "</data></edge>\n"
                for i in t.index.tolist()
            )
        f.writelines(
            f'    <edge source="{i}" target="{j}"><data key="weight">{w!r}</data></edge>\n'
            for (i, j), w in zip(t.edges.tolist(), t.weights.tolist(), strict=True)
        )
        f.write("  </graph>\n</graphml>\n")


def write_movingai(model: FloorModel, path: Path) -> None:
    """The zone grid as a MovingAI ``.map`` (``.`` free, ``@`` not free)."""
    path.write_text(format_movingai_map(model.graph.free))


WRITERS: dict[str, Callable[[FloorModel, Path], None]] = {
    ".npz": write_npz,
    ".mtx": write_mtx,
    ".graphml": write_graphml,
    ".json": write_json,
    ".map": write_movingai,
    ".png": write_png,
}


def write_floor(model: FloorModel, path: Path) -> None:
    """Write a floor model in the format that the file's suffix names.

    Raises:
        ExportError: for an unknown suffix or a file that cannot be written.
    """
    path = Path(path)
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise ExportError(
            f"{path}: unknown output format {path.suffix or '(none)'!r}; use one of "
            + ", ".join(WRITERS)
        )
    if not path.parent.is_dir():
        raise ExportError(f"{path}: the directory {path.parent} does not exist")
    try:
        writer(model, path)
    except OSError as exc:
        raise ExportError(f"{path}: cannot write ({exc.strerror or exc})") from None
