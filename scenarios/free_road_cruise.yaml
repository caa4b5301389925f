name: free-road-cruise
description: No traffic. The ego accelerates from 15 m/s to its 22 m/s set speed in cruise control and keeps its lane.
road: {layout: two_way, length: 2000, lane_width: 3.5, speed_limit: 25.0}
simulation: {duration: 40, step: 0.05, seed: 1}
ego: {x: 100, speed: 15.0, set_speed: 22.0, vehicle: volvo_s60}
