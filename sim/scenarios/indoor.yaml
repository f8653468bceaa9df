# Section III.B indoor experiment: H = 500 px. A 1920x1080 camera with f = 1000 px
# (88 x 57 deg): H = 500 px holds the person about 1.7 m away, their 1000 px box just inside the
# frame. The person walks, stops and walks on; the box comes from a tracker (noisy sensor).
name: indoor
description: paper III.B indoor, H = 500 px, stop-and-go walker, tracker noise
duration_s: 40
camera: {width_px: 1920, height_px: 1080, fx_px: 1000}
target: {H_px: 500}
robot:
  initial: {tilt_rad: 0.0997}
person:
  height_m: 1.8
  trajectory: {type: stop_and_go, start_m: [2.0, 0.0], heading_rad: 0.3, speed_mps: 0.6,
               walk_s: 4.0, stop_s: 2.0}
sensor: {model: noisy, noise_px: 3.0, latency_s: 0.05, dropout_prob: 0.02}
# The room fits the whole walk (the walk ends about 4 m short of the far wall).
world:
  room: {center_m: [8.0, 2.0], size_m: [28, 16]}
