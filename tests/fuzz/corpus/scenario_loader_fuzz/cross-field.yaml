rates: {physics_hz: 1000, control_hz: 30}
duration_s: -1
