"""The physical layer's on-board control: follow the first layer's reference.

A path-following law for a unicycle: the turn rate is the reference's curvature times the
speed, corrected in proportion to the lateral offset from the path and the heading error (a
Kanayama-type tracking controller); for a spin on the spot it turns towards the reference's
heading. Speed is the reference's own: the first layer's speed profile already brakes for
turns, stops and zones not yet released.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agvtwin.physical.model import AgvParams, Command, FleetState

Array = NDArray[np.float64]
K_LATERAL = 4.0
"""Turn-rate correction per metre of lateral offset, per metre driven (1/m^2)."""
K_HEADING = 3.0
"""Turn-rate correction per unit of sin(heading error), per metre driven (1/m)."""
K_SPIN = 4.0
"""Turn rate per radian of heading error when spinning on the spot (1/s)."""


@dataclass(frozen=True)
class Reference:
    """Where each AGV should be: a point on its path, the path's heading and curvature there,
    and the speed to drive at (0 while spinning or standing)."""

    x: Array
    y: Array
    yaw: Array
    curvature: Array
    v: Array


def track(
    state: FleetState,
    ref: Reference,
    params: AgvParams,
    brake: NDArray[np.bool_] | None = None,
    charging: NDArray[np.bool_] | None = None,
) -> Command:
    """The command that steers each AGV onto its reference."""
    dx, dy = state.x - ref.x, state.y - ref.y
    lateral = -np.sin(ref.yaw) * dx + np.cos(ref.yaw) * dy  # > 0: left of the path
    error = (state.yaw - ref.yaw + np.pi) % (2 * np.pi) - np.pi
    speed = np.maximum(state.v, ref.v)
    follow = speed * (ref.curvature - K_LATERAL * lateral - K_HEADING * np.sin(error))
    spinning = (ref.v <= 0) & (state.v <= 1e-6)
    omega = np.where(spinning, -K_SPIN * error, follow)
    n = state.size
    return Command(
        v=ref.v.copy(),
        omega=np.clip(omega, -params.turn_rate, params.turn_rate),
        brake=np.zeros(n, dtype=np.bool_) if brake is None else brake,
        charging=np.zeros(n, dtype=np.bool_) if charging is None else charging,
    )
