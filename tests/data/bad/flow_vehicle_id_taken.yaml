# expect: traffic[0].id: 'f.0' is the id of a vehicle of flows[0]
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 20, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
traffic:
  - {id: f.0, lane: left, x: 1500, speed: 20}
flows:
  - {id: f, lane: left, rate: 600, speed: 20}
