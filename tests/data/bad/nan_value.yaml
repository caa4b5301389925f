# expect: ego.x: must be a finite number
name: bad
simulation: {duration: 20}
ego: {x: .nan, speed: 20.0, set_speed: 22.0}
