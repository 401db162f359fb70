"""What a simulation run measured, as ``agvtwin simulate`` writes it: figures and trajectories."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from agvtwin.maneuver.trajectory import wrap
from agvtwin.sim.engine import Simulation


def report(sim: Simulation, wall_seconds: float) -> dict[str, object]:
    """The run's figures, as ``agvtwin simulate --out`` writes them."""
    m = sim.metrics
    ran = sim.t - sim.options.start  # a run that goes on from a history counts from there
    hours = ran / 3600.0
    rows, cols = sim.setup.graph.shape
    share = sim.occupancy / max(ran, 1e-12)  # AGV-seconds per zone over the run's seconds
    return {
        "sim_seconds": round(ran, 6),
        "start_seconds": sim.options.start,
        "wall_seconds": wall_seconds,
        "real_time_factor": ran / wall_seconds if wall_seconds > 0 else None,
        "agvs": sim.n,
        "planner": sim.options.planner,
        "seed": sim.options.seed,
        "missions_released": m.missions_released,
        "missions_completed": m.missions_completed,
        "throughput_per_hour": m.missions_completed / hours if hours > 0 else 0.0,
        "mean_mission_seconds": float(np.mean(m.mission_seconds)) if m.mission_seconds else None,
        "p95_mission_seconds": (
            float(np.percentile(m.mission_seconds, 95)) if m.mission_seconds else None
        ),
        "distance_m": float(sim.state.odometer.sum()),
        "energy_wh": float(sim.state.energy_wh.sum()),
        "collisions": m.collisions,
        "obstacle_contacts": m.obstacle_contacts,
        "safety_stops": m.safety_stops,
        "deadlocks": m.deadlocks,
        "deadlock_after_seconds": sim.options.deadlock_after,
        "charging_events": m.charging_events,
        "min_soc": m.min_soc,
        "replans": m.replans,
        "plan_steps": m.plan_steps,
        "plan_seconds": m.plan_seconds,
        "link": sim.link.traffic(ran, sim.n),
        "zone_occupancy": {
            "rows": rows,
            "cols": cols,
            "share": np.round(share.reshape(rows, cols), 6).tolist(),
        },
    }


def write_record(sim: Simulation, path: str) -> int:
    """Write the recorded poses as CSV in the map's world frame (t, agv, x, y, yaw, v,
    charge_wh); return the number of rows."""
    rows = np.empty((0, 7)) if not sim.recorded else np.concatenate(sim.recorded)
    x, y = sim.world(rows[:, 2], rows[:, 3])
    yaw = wrap(rows[:, 4] + sim.setup.graph.geometry.corner.yaw)
    table = np.column_stack([rows[:, 0], rows[:, 1], x, y, yaw, rows[:, 5], rows[:, 6]])
    np.savetxt(
        path, table, delimiter=",", header="t,agv,x,y,yaw,v,charge_wh", comments="",
        fmt=["%.2f", "%d", "%.4f", "%.4f", "%.4f", "%.3f", "%.2f"],
    )  # fmt: skip
    return int(table.shape[0])


def write_heatmap(sim: Simulation, path: str, title: str, zone_px: int = 16) -> None:
    """Draw how long AGVs spent in each zone (the run's ``zone_occupancy``) as a PNG: white
    for never, through yellow to dark red for the busiest zone; walls grey; stations ringed."""
    rows, cols = sim.setup.graph.shape
    share = (sim.occupancy / max(sim.t - sim.options.start, 1e-12)).reshape(rows, cols)
    top = max(float(share.max()), 1e-12)
    level = np.sqrt(share / top)  # square root: the quiet zones stay visible
    ramp = np.array([[255, 255, 255], [255, 220, 80], [230, 90, 30], [120, 0, 20]], np.float64)
    x = level * (len(ramp) - 1)
    low = np.minimum(x.astype(np.int64), len(ramp) - 2)
    frac = (x - low)[..., None]
    rgb = ramp[low] * (1 - frac) + ramp[low + 1] * frac
    rgb[~sim.setup.graph.free] = (90, 90, 90)
    big = np.kron(rgb, np.ones((zone_px, zone_px, 1))).astype(np.uint8)
    body = Image.fromarray(big, mode="RGB")
    draw = ImageDraw.Draw(body)
    for a, b in sim.setup.stations.values():
        box = (b * zone_px + 2, a * zone_px + 2, (b + 1) * zone_px - 3, (a + 1) * zone_px - 3)
        draw.ellipse(box, outline=(20, 60, 200), width=2)
    head = 22
    out = Image.new("RGB", (max(body.width, 8 * len(title)), body.height + head), "white")
    out.paste(body, (0, head))
    text = f"{title} (busiest zone: AGVs there {100 * top:.0f} % of the time)"
    ImageDraw.Draw(out).text((6, 4), text, fill=(20, 20, 20))
    out.save(path, format="PNG")
