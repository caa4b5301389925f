# expect: ego.set_speed: 0 (an ego that stands) needs ego.driver: planner and planner.enabled: false
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 20, step: 0.05, seed: 1}
ego: {x: 100, speed: 0.0, set_speed: 0.0}
