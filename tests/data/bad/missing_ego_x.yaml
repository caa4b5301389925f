# expect: ego.x: required field is missing
name: bad
simulation: {duration: 20}
ego: {speed: 20.0, set_speed: 22.0}
