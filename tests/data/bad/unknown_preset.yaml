# expect: ego.vehicle: unknown vehicle preset 'volvo_s90'
name: bad
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0, vehicle: volvo_s90}
