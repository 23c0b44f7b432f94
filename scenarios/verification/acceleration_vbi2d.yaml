# VBI-2D verification case "acceleration" (AccOn) exactly as VBI-2D's numerical script V02 sets
# it up, for comparing with VBI-2D itself (not with `vbi-ros verify`, whose analytical solution
# starts the vehicle at x = 0; use acceleration.yaml for that):
# the sprung mass starts 1 m before the bridge (x0 = -1 m) at a constant 25 m/s, accelerates at
# 10 m/s^2 from x = 0 until it leaves the bridge at x = 25 m (33.541 m/s), then keeps that speed.
# Ramp 10 mm from L/3 to L/2, vehicle damping 4e5 N s/m, 60 elements, table 'Y' beam (25 m),
# undamped, max_accurate_frq 500 Hz -> 2 x 500 = 1000 steps/s (VBI-2D's rule, steps_per_period 2).
# In VBI-2D-compatible mode (set below) the run follows VBI-2D's grid (VBI2D_FEATURES §2.3,
# §5, §10.3): a constant-speed tail to x = 25.01 m gives t_end = 0.04 + 25/29.2705 + 0.01/33.541
# = 0.8944001 s, ceil(1000 t_end) = 895 steps (896 samples), dt = t_end/895 = 0.00099933 s, and
# the ramp is sampled on the 0.01 m profile grid.
name: verification_acceleration_vbi2d
description: VBI-2D V02 AccOn - ramp, damping, 10 m/s^2 on the bridge, start at x0 = -1 m
bridge:
  length: 25.0
  elements: 60
  table: Y                  # Li (2006): E 3.5e10 Pa, I 1.3901 m^4, 18358 kg/m at 25 m
  damping_ratio: 0.0
profile:
  type: ramp
  x_start: 8.333333333333334  # L/3
  x_end: 12.5                 # L/2
  height: 0.01
vehicles:
  - name: sprung_mass
    model: sprung_mass
    mass: 5750          # kg
    stiffness: 1.595e6  # N/m
    damping: 4.0e5      # N s/m
    motion:
      direction: left_to_right
      start_x: -1.0
      speed: 25.0
      acceleration: 10.0
solver:
  max_accurate_frequency: 500   # Hz (VBI-2D max_accurate_frq)
  steps_per_period: 2           # VBI-2D's rule: 2 x 500 = 1000 steps/s
  vbi2d_compatible: true
