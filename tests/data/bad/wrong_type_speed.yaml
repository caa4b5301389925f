# expect: ego.speed: must be a number (got 'fast')
name: bad
simulation: {duration: 20}
ego: {x: 100, speed: fast, set_speed: 22.0}
