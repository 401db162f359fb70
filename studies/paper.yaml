name: paper
description: >-
  The paper's claim, measured: its planner (Dijkstra per AGV with the waiting strategy) "does
  not act optimally and in a crowded environment the probability of deadlock is high". Both
  planners on the built-in example factory (the paper's kind of floor: workstations, racks and
  docks in one hall, 1 m zones) with six times its missions, so that demand outruns the fleet,
  as the fleet grows from 2 AGVs until ours stops gaining throughput.
scenarios: [example-factory]
planners: [paper, epibt]
agvs: [2, 4, 8, 16, 24, 32]
parameters:
  mission_rate: [6.0]
seeds: [0, 1]
duration: 1800
soc_every: 60
