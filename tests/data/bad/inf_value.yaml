# expect: road.length: must be a finite number
name: bad
road: {length: .inf}
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
