# A one-way two-lane road (scenarios/one_way_adjacent.yaml): a slow leader in the ego lane and
# a stream of faster same-direction cars in the left lane; random draws of the stream's rate
# and speed and of the leader's speed.
#   cosim batch scenarios/batch_one_way_adjacent.yaml --out runs/one_way_adjacent
#   cosim report runs/one_way_adjacent --by flows.adjacent.rate --plot
scenario: one_way_adjacent.yaml
runs: 100
seed: 3
sampling: random
vary:
  flows.adjacent.rate: {choice: [0, 300, 600, 900, 1200]}    # vehicles per hour
  flows.adjacent.speed.mean: {uniform: [22, 30]}             # m/s
  traffic.lead.speed: {uniform: [12, 18]}                    # m/s
group_by: [flows.adjacent.rate]
