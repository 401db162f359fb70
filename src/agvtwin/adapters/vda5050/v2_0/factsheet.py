"""``factsheet`` in 2.0: as 2.1, but header id, timestamp and ``heightMin`` are required, the
localization and navigation types are free text, and it has ``localizationParameters`` where
2.1 has ``vehicleConfig``."""

from __future__ import annotations

from pydantic import Field

from agvtwin.adapters.vda5050.v2_1 import factsheet as v2_1
from agvtwin.adapters.vda5050.v2_1.factsheet import (
    AgvGeometry,
    LoadSpecification,
    ProtocolFeatures,
    ProtocolLimits,
)

__all__ = ["AgvGeometry", "Factsheet", "LoadSpecification", "PhysicalParameters",
           "ProtocolFeatures", "ProtocolLimits", "TypeSpecification"]  # fmt: skip


class TypeSpecification(v2_1.TypeSpecification):
    """The AGV's series, kinematics and class (types as free text)."""

    localization_types: list[str]  # type: ignore[assignment]
    navigation_types: list[str]  # type: ignore[assignment]


class PhysicalParameters(v2_1.PhysicalParameters):
    """Speeds, accelerations and size (``heightMin`` required)."""

    height_min: float


class Factsheet(v2_1.Factsheet):
    """An AGV's factsheet."""

    header_id: int = Field(ge=0)
    timestamp: str
    type_specification: TypeSpecification
    physical_parameters: PhysicalParameters
    localization_parameters: dict[str, object] | None = None
