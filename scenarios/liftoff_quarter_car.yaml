# Wheel lift-off (issue 15): a light quarter car (600 kg body, 60 kg axle, tyre 3.0e+5 N/m,
# static tyre deflection 21.6 mm) at 20 m/s over a 50 mm drop in the deck at x = 10 m. The
# axle cannot follow the road down: with `contact: unilateral` it leaves the deck (0 N) and
# lands again about 26 ms later; with the default `contact: linear` (VBI-2D) the tyre pulls
# the deck instead (contact force down to -8.5 kN, 17 ms in tension). `vbi-ros simulate` lists the lift-off
# either way (first time, duration, intervals).
name: liftoff_quarter_car
description: quarter car thrown off a 50 mm drop on a 25 m bridge, unilateral contact
bridge:
  length: 25.0
  elements: 20
  table: Y                        # E 3.5e10 Pa, I 1.3901 m^4, 18358 kg/m
  damping_ratio: 0.02
profile:
  type: step
  x: 10.0                         # m
  height: -0.05                   # m: the road drops 50 mm
vehicles:
  - name: quarter_car
    model: quarter_car
    body_mass: 600                # kg
    suspension_stiffness: 2.0e+4  # N/m
    suspension_damping: 1.5e+3    # N s/m
    axle_mass: 60                 # kg
    tyre_stiffness: 3.0e+5        # N/m
    tyre_damping: 0               # N s/m
    motion: {direction: left_to_right, start_x: 0.0, speed: 20.0}
solver:
  dt: 2.0e-4                      # s
  contact: unilateral
