name: aws-warehouse
description: >-
  The AWS RoboMaker small warehouse (map 005, 14 m x 21 m, 1 m zones, MIT-0 licence): 20 AGVs
  move goods from two inbound bays to three shelves, from the shelves to three picking
  stations, and from there to two outbound bays, through one-zone aisles and dead ends.
floor: {map: ../aws_small_warehouse/map.yaml, zone_size: 1.0, largest_component: true}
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
fleet:
  count: 20
  heading: E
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
