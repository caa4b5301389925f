# expect: invalid YAML
name: !!python/object/apply:os.system ['echo hacked']
simulation: {duration: 20}
ego: {x: 100, speed: 20.0, set_speed: 22.0}
