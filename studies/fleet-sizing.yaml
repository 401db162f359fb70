name: fleet-sizing
description: >-
  How many AGVs and chargers does the AWS small warehouse need for 200 missions an hour? The
  warehouse with three chargers and small batteries (scenarios/aws-warehouse-charging.yaml),
  its missions two and a half times as often (about 240 released an hour), for an hour, with
  1, 2 or 3 of its chargers and 4 to 24 AGVs.
scenarios: [scenarios/aws-warehouse-charging.yaml]
planners: [epibt]
agvs: [4, 8, 12, 16, 20, 24]
parameters:
  chargers: [1, 2, 3]
  mission_rate: [2.5]
seeds: [0, 1, 2]
duration: 3600
soc_every: 60
target_throughput: 200
