name: line
description: person walking away in a straight line at 0.6 m/s
duration_s: 20
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.1171}
person:
  height_m: 1.8
  trajectory: {type: line, start_m: [1.7, 0.0], heading_rad: 0.4, speed_mps: 0.6}
# The room fits the whole walk (the walk ends about 3 m short of the far wall).
world:
  room: {center_m: [5.5, 2.0], size_m: [20, 14]}
