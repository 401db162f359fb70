"""The class diagram of the twin model (the paper's Fig. 1), generated from the classes.

Read from the dataclasses themselves (their fields and field types), so that the diagram
cannot drift from the code. ``agvtwin uml`` prints it as Mermaid or PlantUML.
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from enum import Enum
from typing import Any

from agvtwin.twin import events, model

FORMATS = ("mermaid", "plantuml")


def _classes() -> list[type[Any]]:
    return [model.TwinSnapshot, model.AgvTwin, model.Status, *events.EVENT_TYPES.values()]


def _members(cls: type[Any]) -> list[str]:
    if isinstance(cls, type) and issubclass(cls, Enum):
        return [m.name for m in cls]
    if is_dataclass(cls):
        return [f"{f.name}: {f.type}" for f in fields(cls)]
    return []


def class_diagram(fmt: str = "mermaid") -> str:
    """The twin's class diagram in ``fmt`` (one of :data:`FORMATS`)."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown UML format {fmt!r}; choose one of {', '.join(FORMATS)}")
    classes = _classes()
    relations = [
        ("TwinSnapshot", "AgvTwin", "agvs", "1", "*"),
        ("AgvTwin", "Status", "status", "1", "1"),
    ]
    changes = [c.__name__ for c in events.EVENT_TYPES.values()]
    lines: list[str] = []
    if fmt == "mermaid":
        lines.append("classDiagram")
        for cls in classes:
            lines.append(f"  class {cls.__name__} {{")
            if issubclass(cls, Enum):
                lines.append("    <<enumeration>>")
            lines += [f"    {m}" for m in _members(cls)]
            lines.append("  }")
        for a, b, label, ma, mb in relations:
            lines.append(f'  {a} "{ma}" o-- "{mb}" {b} : {label}')
        lines += [f"  {name} ..> TwinSnapshot : apply()" for name in changes]
    else:
        lines.append("@startuml")
        for cls in classes:
            kind = "enum" if issubclass(cls, Enum) else "class"
            lines.append(f"{kind} {cls.__name__} {{")
            lines += [f"  {m}" for m in _members(cls)]
            lines.append("}")
        for a, b, label, ma, mb in relations:
            lines.append(f'{a} "{ma}" o-- "{mb}" {b} : {label}')
        lines += [f"{name} ..> TwinSnapshot : apply()" for name in changes]
        lines.append("@enduml")
    return "\n".join(lines) + "\n"
