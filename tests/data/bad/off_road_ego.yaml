# expect: ego.x: ego is off the road
name: bad
road: {length: 2000}
simulation: {duration: 20}
ego: {x: 1, speed: 20.0, set_speed: 22.0}
