# expect: planner.detection_range: must be <= ego.sensor_range (400 m): nothing beyond the sensor range is seen; got 1000
name: bad
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 20, step: 0.05, seed: 1}
ego: {x: 100, speed: 20.0, set_speed: 22.0, sensor_range: 400}
planner: {detection_range: 1000}
