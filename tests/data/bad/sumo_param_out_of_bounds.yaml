# expect: traffic[0].sumo_params: sigma: must be <= 1 (got 1.5)
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 20, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
traffic:
  - {id: a, lane: ego, x: 300, speed: 10, driver: sumo, sumo_params: {sigma: 1.5}}
