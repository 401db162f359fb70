"""The physical layer's AGV: parameters, state, and one pure time step for the whole fleet.

An AGV is a unicycle (a differential drive that can turn on the spot): pose ``(x, y, yaw)``,
forward speed ``v`` and turn rate ``omega``, plus its battery. :func:`step` is the transition
``step(state, command, dt, params) -> state`` (the shape of Gymnasium's ``phys2d``
models), vectorised over the fleet with numpy: speed follows the command within the
acceleration (or the harder emergency deceleration when braking), turn rate within its limit,
the pose integrates exactly along the arc, and the battery drains per second and per metre and
fills while charging.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from agvtwin.errors import ParameterError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class AgvParams:
    """One AGV type. Defaults are close to a MiR100 (1.5 m/s, 890 x 580 mm, 24 V 40 Ah
    lithium battery, about 10 h of work per charge); the footprint is the circle the AGV
    turns in.

    Attributes:
        max_speed: m/s forward.
        acceleration: m/s^2 for speeding up and normal braking.
        brake_deceleration: m/s^2 for the safety stop.
        lateral_acceleration: m/s^2 allowed in turns.
        turn_rate: rad/s on the spot.
        footprint_radius: m.
        safety_gap: m kept clear in front beyond the braking distance; closer, the AGV stops.
        can_spin: whether it can turn on the spot.
        battery_wh: usable battery capacity.
        idle_w: power drawn all the time (electronics, sensors).
        wh_per_m: energy per metre driven.
        charging_w: charging power at a charging station.
    """

    max_speed: float = 1.5
    acceleration: float = 0.5
    brake_deceleration: float = 1.0
    lateral_acceleration: float = 0.5
    turn_rate: float = 1.0
    footprint_radius: float = 0.45
    safety_gap: float = 0.02
    can_spin: bool = True
    battery_wh: float = 960.0
    idle_w: float = 40.0
    wh_per_m: float = 0.02
    charging_w: float = 500.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "can_spin":
                continue
            if f.name in ("idle_w", "wh_per_m", "safety_gap"):
                if value < 0:
                    raise ParameterError(f"AGV parameter {f.name} must be >= 0, got {value}")
            elif not value > 0:
                raise ParameterError(f"AGV parameter {f.name} must be > 0, got {value}")


@dataclass(frozen=True)
class FleetState:
    """The state of every AGV, one array entry per AGV.

    Attributes:
        x, y: position, m.
        yaw: heading, rad counter-clockwise from the x axis.
        v: forward speed, m/s (never negative: AGVs drive forward).
        omega: turn rate, rad/s.
        charge_wh: energy in the battery.
        odometer: metres driven so far.
        energy_wh: energy drawn so far.
    """

    x: Array
    y: Array
    yaw: Array
    v: Array
    omega: Array
    charge_wh: Array
    odometer: Array
    energy_wh: Array

    @property
    def size(self) -> int:
        """Number of AGVs."""
        return int(self.x.size)


@dataclass(frozen=True)
class Command:
    """What each AGV is told to do for one step.

    Attributes:
        v: target forward speed, m/s.
        omega: target turn rate, rad/s.
        brake: AGVs that must stop as hard as they can (the safety action).
        charging: AGVs standing on a charger.
    """

    v: Array
    omega: Array
    brake: NDArray[np.bool_]
    charging: NDArray[np.bool_]


def fleet(
    x: Array, y: Array, yaw: Array, params: AgvParams, charge: float | Array = 1.0
) -> FleetState:
    """A fleet at rest at the given poses with batteries ``charge`` (share, one for all or one
    per AGV) full."""
    n = np.asarray(x).size
    zeros = np.zeros(n)
    return FleetState(
        np.asarray(x, dtype=np.float64).copy(),
        np.asarray(y, dtype=np.float64).copy(),
        np.asarray(yaw, dtype=np.float64).copy(),
        zeros.copy(),
        zeros.copy(),
        np.broadcast_to(np.asarray(charge, dtype=np.float64) * params.battery_wh, (n,)).copy(),
        zeros.copy(),
        zeros.copy(),
    )


def step(state: FleetState, command: Command, dt: float, params: AgvParams) -> FleetState:
    """The fleet ``dt`` seconds later under ``command``."""
    rate = np.where(command.brake, params.brake_deceleration, params.acceleration)
    flat = state.charge_wh <= 0.0  # an empty battery drives nothing
    target = np.where(command.brake | flat, 0.0, np.clip(command.v, 0.0, params.max_speed))
    v = state.v + np.clip(target - state.v, -rate * dt, params.acceleration * dt)
    omega = np.clip(command.omega, -params.turn_rate, params.turn_rate)
    omega = np.where(command.brake & (state.v > 0), 0.0, omega)
    mean_v = (state.v + v) / 2  # speed changes linearly over the step
    distance = mean_v * dt
    turn = omega * dt
    # exact integration along the arc (a straight line when the AGV does not turn)
    small = np.abs(turn) < 1e-9
    safe = np.where(small, 1.0, turn)
    chord = np.where(small, distance, distance * np.sin(safe / 2) / (safe / 2))
    mid = state.yaw + turn / 2
    x = state.x + chord * np.cos(mid)
    y = state.y + chord * np.sin(mid)
    yaw = (state.yaw + turn + np.pi) % (2 * np.pi) - np.pi
    used = (params.idle_w * dt / 3600.0) + params.wh_per_m * distance
    gained = np.where(command.charging, params.charging_w * dt / 3600.0, 0.0)
    charge = np.clip(state.charge_wh - used + gained, 0.0, params.battery_wh)
    return replace(
        state,
        x=x,
        y=y,
        yaw=yaw,
        v=v,
        omega=omega,
        charge_wh=charge,
        odometer=state.odometer + distance,
        energy_wh=state.energy_wh + used,
    )
