"""The twin's class diagram is generated from the classes, so it lists what the code has."""

from dataclasses import fields

from agvtwin.twin.events import EVENT_TYPES
from agvtwin.twin.model import AgvTwin, TwinSnapshot
from agvtwin.twin.uml import class_diagram
from tests.cli.test_floor_cli import run


def test_the_diagram_lists_every_class_and_field_of_the_model() -> None:
    for fmt in ("mermaid", "plantuml"):
        text = class_diagram(fmt)
        for cls in (TwinSnapshot, AgvTwin, *EVENT_TYPES.values()):
            assert f"class {cls.__name__}" in text
            for f in fields(cls):
                assert f"{f.name}: " in text
        assert "TwinSnapshot" in text and "o--" in text


def test_uml_command_prints_mermaid_and_refuses_unknown_formats(monkeypatch, capsys) -> None:
    code, out, _ = run(monkeypatch, capsys, "uml")
    assert code == 0 and out.startswith("classDiagram")
    code, out, _ = run(monkeypatch, capsys, "uml", "--format", "plantuml")
    assert code == 0 and out.startswith("@startuml") and out.rstrip().endswith("@enduml")
    code, _, err = run(monkeypatch, capsys, "uml", "--format", "svg")
    assert code == 2 and "unknown --format" in err
