# The braking-leader family: the ego (20 m/s, set speed 22) closes in on a leader at 17 m/s that
# brakes at some time to a lower speed, with one oncoming car 600-1600 m ahead
# (scenarios/brake_approach_oncoming.yaml), the planner beside SUMO's own driver, paired: each of
# the 120 sampled points is run with both drivers on the same draws and seed (240 runs).
#   cosim batch scenarios/batch_braking_leader.yaml --out runs/braking_leader
#   cosim report runs/braking_leader --by ego.driver
scenario: brake_approach_oncoming.yaml
runs: 120                 # points, x 2 drivers
seed: 17
sampling: lhs
vary:
  traffic.lead.speed_changes.0.at: {uniform: [2, 12]}      # s, when the leader brakes
  traffic.lead.speed_changes.0.speed: {uniform: [5, 14]}   # m/s, down to
  traffic.lead.speed_changes.0.accel: {uniform: [2, 6]}    # m/s^2, how hard
  traffic.oncoming_car.x: {uniform: [700, 1700]}           # m (600-1600 m ahead of the ego)
  ego.driver: {choice: [planner, sumo]}
pair_by: [ego.driver]
group_by: [ego.driver]
