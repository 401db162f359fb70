name: example-factory
description: >-
  The built-in example factory (40 m x 24 m, 1 m zones): 8 AGVs carry parts from the docks
  to the racks, from the racks to six workstations and finished goods back to the docks.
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
