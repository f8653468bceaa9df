# Section III.B outdoor experiment: H = 300 px with the indoor camera (1920x1080, f = 1000 px)
# holds the person about 2.9 m away. They wander at 0.5 m/s (seeded random walk).
name: outdoor
description: paper III.B outdoor, H = 300 px, random walk at 0.5 m/s, tracker noise
duration_s: 60
camera: {width_px: 1920, height_px: 1080, fx_px: 1000}
target: {H_px: 300}
robot:
  initial: {tilt_rad: 0.0666}
person:
  height_m: 1.8
  trajectory: {type: random_walk, start_m: [3.0, 0.0], heading_rad: 0.0, speed_mps: 0.5,
               turn_rate_std_radps: 0.25}
sensor: {model: noisy, noise_px: 3.0, latency_s: 0.05, dropout_prob: 0.02}
# The room fits the whole walk (far walls stand in for the buildings: a 30 m walk from the start cannot reach them).
world:
  room: {center_m: [0.0, 0.0], size_m: [80, 80]}
