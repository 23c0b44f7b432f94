# The bridge of the Z24-like campaigns (scenarios/campaigns/z24_like.yaml, z24_quick.yaml):
# a three-span 14 + 30 + 14 m continuous beam on pinned supports, the span arrangement of the
# Z24 bridge (Switzerland; Peeters & De Roeck 2001), with a uniform section tuned so that the
# first vertical bending frequency is 3.9 Hz at the reference temperature (Z24: 3.9 Hz).
# 2D beam: only the vertical bending modes exist (about 3.9, 10.4 and 14.0 Hz here; Z24's
# bending modes 1, 3, 5: 3.9, 9.8, 12.4 Hz); torsion is out of scope.
# E is E0 at the campaign's reference temperature; the campaign scales EI per segment.
name: z24_bridge
description: Z24-like three-span 14+30+14 m continuous beam, f1 = 3.9 Hz at T0
bridge:
  length: 58.0                    # m
  elements: 58                    # 1 m each
  youngs_modulus: 3.5e10          # Pa (E0 at the campaign's reference temperature)
  second_moment_of_area: 0.68     # m^4
  mass_per_length: 12000          # kg/m
  damping_ratio: 0.01             # 1 % at the first two modes (Rayleigh)
  supports:
    - {x: 0.0,  vertical_stiffness: fixed, rotational_stiffness: free}
    - {x: 14.0, vertical_stiffness: fixed, rotational_stiffness: free}
    - {x: 44.0, vertical_stiffness: fixed, rotational_stiffness: free}
    - {x: 58.0, vertical_stiffness: fixed, rotational_stiffness: free}
profile:
  type: iso8608
  road_class: A
  seed: 24
  length: 400.0                   # m, x = -200..200 m: covers the approaches of the traffic
  dx: 0.01
  moving_average: {window_length: 0.24}
vehicles: []
solver:
  dt: 0.005                       # s (200 Hz; sensors decimated to 50 Hz)
  procedure: coupled
