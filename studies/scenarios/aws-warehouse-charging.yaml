name: aws-warehouse-charging
description: >-
  The AWS RoboMaker small warehouse (aws-warehouse) with three chargers and small batteries
  (120 Wh, starting between 30 % and 90 %), so that charging shapes an hour's work: how many
  AGVs and chargers the floor needs for its missions.
floor: {map: ../../src/agvtwin/data/aws_small_warehouse/map.yaml, zone_size: 1.0, largest_component: true}
stations:
  - {name: inbound-1, kind: dock, zone: [0, 0]}
  - {name: inbound-2, kind: dock, zone: [2, 0]}
  - {name: pick-1, kind: workstation, zone: [9, 0]}
  - {name: pick-2, kind: workstation, zone: [13, 0]}
  - {name: pick-3, kind: workstation, zone: [18, 0]}
  - {name: outbound-1, kind: dock, zone: [0, 7]}
  - {name: outbound-2, kind: dock, zone: [7, 11]}
  - {name: shelf-1, kind: storage, zone: [12, 7]}
  - {name: shelf-2, kind: storage, zone: [16, 11]}
  - {name: shelf-3, kind: storage, zone: [19, 10]}
  - {name: charger-1, kind: charger, zone: [11, 1]}
  - {name: charger-2, kind: charger, zone: [4, 0]}
  - {name: charger-3, kind: charger, zone: [16, 0]}
fleet:
  count: 10
  heading: E
  charge: [0.3, 0.5, 0.7, 0.9, 0.4, 0.6, 0.8, 0.35, 0.55, 0.75]
  agv: {battery_wh: 120}
missions:
  dwell: 10
  per_hour:
    inbound-1: {shelf-1: 4, shelf-2: 4, shelf-3: 4}
    inbound-2: {shelf-1: 4, shelf-2: 4, shelf-3: 4}
    shelf-1: {pick-1: 4, pick-2: 4, pick-3: 4}
    shelf-2: {pick-1: 4, pick-2: 4, pick-3: 4}
    shelf-3: {pick-1: 4, pick-2: 4, pick-3: 4}
    pick-1: {outbound-1: 6, outbound-2: 6}
    pick-2: {outbound-1: 6, outbound-2: 6}
    pick-3: {outbound-1: 6, outbound-2: 6}
planner: epibt
seed: 0
duration: 3600
dt: 0.1
deadlock_after: 120
