name: factory-twin
description: >-
  The example factory run through its digital twin: four AGVs start with low batteries and
  three chargers to share, a pallet is put down in the narrow passage between the halls from 120 s
  to 600 s, and a person walks round the workstations; the AGVs' range sensors tell the
  twin, which regenerates the graph and replans.
floor: {map: example, zone_size: 1.0}
stations:
  - {name: ws-1, kind: workstation, x: 4.5, y: 18.5}
  - {name: ws-2, kind: workstation, x: 11.5, y: 18.5}
  - {name: ws-3, kind: workstation, x: 18.5, y: 18.5}
  - {name: ws-4, kind: workstation, x: 4.5, y: 11.5}
  - {name: ws-5, kind: workstation, x: 11.5, y: 11.5}
  - {name: ws-6, kind: workstation, x: 18.5, y: 11.5}
  - {name: charger-1, kind: charger, x: 2.5, y: 0.5}
  - {name: charger-2, kind: charger, x: 5.5, y: 0.5}
  - {name: charger-3, kind: charger, x: 8.5, y: 0.5}
  - {name: dock-1, kind: dock, x: 39.5, y: 12.5}
  - {name: dock-2, kind: dock, x: 39.5, y: 11.5}
  - {name: rack-1a, kind: storage, x: 32.5, y: 20.5}
  - {name: rack-1b, kind: storage, x: 35.5, y: 20.5}
  - {name: rack-2a, kind: storage, x: 32.5, y: 17.5}
  - {name: rack-2b, kind: storage, x: 35.5, y: 17.5}
  - {name: rack-3a, kind: storage, x: 32.5, y: 14.5}
  - {name: rack-3b, kind: storage, x: 35.5, y: 14.5}
  - {name: rack-4a, kind: storage, x: 32.5, y: 7.5}
  - {name: rack-4b, kind: storage, x: 35.5, y: 7.5}
  - {name: rack-5a, kind: storage, x: 32.5, y: 4.5}
  - {name: rack-5b, kind: storage, x: 35.5, y: 4.5}
  - {name: rack-6a, kind: storage, x: 32.5, y: 1.5}
  - {name: rack-6b, kind: storage, x: 35.5, y: 1.5}
fleet:
  count: 8
  heading: E
  charge: [0.17, 0.16, 0.19, 0.18, 0.7, 0.8, 0.6, 0.9]
missions:
  dwell: 10
  per_hour:
    dock-1: {rack-1a: 1.5, rack-2a: 1.5, rack-3a: 1.5, rack-4a: 1.5, rack-5a: 1.5, rack-6a: 1.5}
    dock-2: {rack-1a: 1.5, rack-2a: 1.5, rack-3a: 1.5, rack-4a: 1.5, rack-5a: 1.5, rack-6a: 1.5}
    rack-1b: {ws-1: 6.0}
    rack-2b: {ws-2: 6.0}
    rack-3b: {ws-3: 6.0}
    rack-4b: {ws-4: 6.0}
    rack-5b: {ws-5: 6.0}
    rack-6b: {ws-6: 6.0}
    ws-1: {dock-1: 6.0}
    ws-2: {dock-2: 6.0}
    ws-3: {dock-1: 6.0}
    ws-4: {dock-2: 6.0}
    ws-5: {dock-1: 6.0}
    ws-6: {dock-2: 6.0}
planner: epibt
seed: 0
duration: 3600
dt: 0.1
deadlock_after: 120
obstacles:
  pallets:
    - {zone: [19, 26], appear: 120, remove: 600}
  walkers:
    - {waypoints: [[13, 2], [13, 21], [17, 21], [17, 2]], speed: 1.0, start: 30}
twin:
  cycle: 0.5
  recalculation: 2.0
  state_interval: 1.0
  sensor: {range: 5.0, fov: 270, rays: 91, period: 0.5}
  charging: {reserve: 0.15, target: 0.3, max_seconds: 900}
  monitor: {after: 120}
