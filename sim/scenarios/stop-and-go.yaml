name: stop-and-go
description: person walking 3 s, standing 2 s, repeatedly, at 0.8 m/s
duration_s: 30
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.1171}
person:
  height_m: 1.8
  trajectory: {type: stop_and_go, start_m: [1.7, 0.0], heading_rad: -0.3, speed_mps: 0.8,
               walk_s: 3.0, stop_s: 2.0}
# The room fits the whole walk (the walk ends about 3.5 m short of the far wall).
world:
  room: {center_m: [7.0, -1.5], size_m: [24, 14]}
