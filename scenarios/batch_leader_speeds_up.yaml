# The leader that speeds up while it is being passed: the ego (19.44 m/s, set speed 24) closes
# in on a leader at 15 m/s that, at some time, speeds up to 17-23.5 m/s (below the ego's set
# speed) at 0.5-3 m/s^2, in an oncoming stream of 300 veh/h (scenarios/leader_speeds_up.yaml);
# the planner beside SUMO's own driver, paired: each of the 60 sampled points is run with both
# drivers on the same draws and seed (120 runs).
#   cosim batch scenarios/batch_leader_speeds_up.yaml --out runs/leader_speeds_up
#   cosim report runs/leader_speeds_up --by ego.driver
scenario: leader_speeds_up.yaml
runs: 60                  # points, x 2 drivers
seed: 23
sampling: lhs
vary:
  traffic.lead.speed_changes.0.at: {uniform: [1, 14]}        # s, when the leader speeds up
  traffic.lead.speed_changes.0.speed: {uniform: [17, 23.5]}  # m/s, up to
  traffic.lead.speed_changes.0.accel: {uniform: [0.5, 3]}    # m/s^2, how briskly
  ego.driver: {choice: [planner, sumo]}
pair_by: [ego.driver]
group_by: [ego.driver]
