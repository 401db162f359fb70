"""The project's own exception types.

Every error a user can cause (a bad file, a bad parameter, an unreachable goal) raises a subclass
of :class:`AgvtwinError` whose message names the input and says what to do. The CLI prints such a
message on one line and exits with status 2; anything else is a bug and keeps its traceback.
"""

from pydantic import ValidationError


class AgvtwinError(Exception):
    """Base class of all errors a user can cause."""


class MapError(AgvtwinError):
    """A map file is missing, unreadable, truncated or inconsistent."""


class ParameterError(AgvtwinError):
    """An option or parameter has a value that cannot work (e.g. a zone size <= 0)."""


class UnchangedError(AgvtwinError):
    """An operator's action that would change nothing (a zone blocked twice, an AGV resumed
    that is not paused, a charge asked twice): refused with what the state is, and nothing
    is stored (the REST API answers 409)."""


class EmptyFloorError(AgvtwinError):
    """The floor has no free zone, so there is nothing to plan on."""


class NoPathError(AgvtwinError):
    """No path connects two zones of the floor graph."""


class ExportError(AgvtwinError):
    """A graph cannot be written to the requested file or format."""


def describe_validation_error(source: str, exc: ValidationError) -> str:
    """One line naming every problem a pydantic ``ValidationError`` found in ``source``.

    Each problem is given with its path in the file (``fleet.agvs[2].speed: ...``) so that the
    user can find it without reading a traceback.
    """
    problems = []
    for err in exc.errors():
        where = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in err["loc"])
        where = where.replace(".[", "[") or "(top level)"
        problems.append(f"{where}: {err['msg']}")
    return f"{source}: " + "; ".join(problems)


class PlanError(AgvtwinError):
    """A planning instance is malformed (a start or goal off the floor, two AGVs on one zone)."""


class PlanValidationError(Exception):
    """A plan breaks a rule: wrong start or goal, a jump, a vertex or a swap conflict.

    Raised by the validator before any plan leaves a planner: a bug in a planner must never
    reach a vehicle. It is not an :class:`AgvtwinError`: from a planner it is a bug, which the
    CLI reports with its traceback instead of as a user's mistake.
    """
