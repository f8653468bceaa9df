name: random-walk
description: seeded random walk at 0.7 m/s, tracker noise
duration_s: 40
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.1171}
person:
  height_m: 1.8
  trajectory: {type: random_walk, start_m: [1.7, 0.0], heading_rad: 0.0, speed_mps: 0.7,
               turn_rate_std_radps: 0.5}
sensor: {model: noisy, noise_px: 1.0, latency_s: 0.025, dropout_prob: 0.01}
# The room fits the whole walk (a 28 m walk from the start cannot reach the walls, whatever the seed).
world:
  room: {center_m: [0.0, 0.0], size_m: [70, 70]}
