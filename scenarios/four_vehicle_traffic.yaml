# Four vehicles from the catalogue (scenarios/vehicles/) in both directions on a 25 m Li (2006)
# table 'Y' bridge (E 3.5e10 Pa, I 1.3901 m^4, 18358 kg/m; f1 = 4.09 Hz), 3 % damping.
# They enter at different times through their start positions (all start moving at t = 0):
#   car            left to right, front axle at -10 m, 27 m/s  -> on the bridge at 0.37 s
#   5-axle truck   left to right, front axle at -60 m, 22 m/s  -> at 2.73 s
#   2-axle truck   right to left, front axle at  35 m, 20 m/s  -> at 0.50 s
#   3-axle truck   right to left, front axle at  90 m, 18 m/s  -> at 3.61 s
# Road: ISO 8608 class A with a fixed seed, smoothed by the 0.24 m tyre-patch moving average.
name: four_vehicle_traffic
description: car and three trucks in both directions on a 25 m table-Y bridge
bridge:
  length: 25.0
  elements: 40
  table: Y
  damping_ratio: 0.03
profile:
  type: iso8608
  road_class: A
  seed: 2024
  moving_average: {window_length: 0.24}   # m
vehicles:
  - name: car
    model: two_axle
    body_mass: 1400                        # kg, sprung mass (body, engine, occupants)
    body_pitch_inertia: 2100               # kg m^2, about the body CoG (radius of gyration ~1.22 m)
    suspension_stiffness: [40.0e+3, 36.0e+3] # N/m per axle (2 x 20 / 2 x 18 kN/m wheel rates)
    suspension_damping: [3.0e+3, 2.8e+3]     # N s/m per axle (~0.25-0.3 of critical)
    axle_mass: [90, 80]                    # kg, unsprung mass per axle (2 wheels, hubs, brakes)
    tyre_stiffness: [400.0e+3, 400.0e+3]     # N/m per axle (2 x 200 kN/m radial tyre stiffness)
    tyre_damping: [0, 0]                   # N s/m (tyre damping neglected)
    axle_positions: [-1.20, 1.50]          # m rearward from the body CoG: wheelbase 2.70 m
    motion: {direction: left_to_right, start_x: -10.0, speed: 27.0}
  - name: articulated_truck
    model: tractor_semitrailer_2a3
    tractor_mass: 4500                     # kg
    tractor_pitch_inertia: 4604            # kg m^2
    trailer_mass: 31450                    # kg (semitrailer + payload)
    trailer_pitch_inertia: 16302           # kg m^2
    kingpin_behind_tractor_cog: 2.15       # m (VBI-2D b1)
    kingpin_ahead_of_trailer_cog: 6.15     # m (VBI-2D a2)
    suspension_stiffness: [400.0e+3, 1000.0e+3, 750.0e+3, 750.0e+3, 750.0e+3]  # N/m
    suspension_damping: [1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3, 1.0e+3]              # N s/m
    axle_mass: [700, 1100, 750, 750, 750]                                # kg
    tyre_stiffness: [1750.0e+3, 3500.0e+3, 3500.0e+3, 3500.0e+3, 3500.0e+3]   # N/m
    tyre_damping: [1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4, 1.0e+4]                    # N s/m
    axle_positions: [-0.5, 2.5, 1.8, 2.9, 4.0]  # m: axles 1-2 from the tractor CoG, 3-5 from the trailer CoG (VBI-2D dj)
    motion: {direction: left_to_right, start_x: -60.0, speed: 22.0}
  - name: rigid_truck_2axle
    model: two_axle
    body_mass: 10500                       # kg
    body_pitch_inertia: 50000              # kg m^2
    suspension_stiffness: [6.0e+6, 6.0e+6]   # N/m
    suspension_damping: [1.0e+4, 1.0e+4]     # N s/m
    axle_mass: [900, 900]                  # kg
    tyre_stiffness: [1.75e+6, 1.75e+6]       # N/m
    tyre_damping: [0, 0]                   # N s/m
    axle_positions: [-2.5, 2.5]            # m rearward from the body CoG (VBI-2D dj): wheelbase 5 m
    motion: {direction: right_to_left, start_x: 35.0, speed: 20.0}
  - name: rigid_truck_3axle
    model: custom
    bodies:
      - mass: 21255                        # kg, chassis + body + payload (sprung)
        pitch_inertia: 85000               # kg m^2, about the body CoG (radius of gyration 2.0 m)
    axles:
      - body: 0                            # front axle, single tyre contact
        position: -3.207                   # m rearward from the body CoG (i.e. 3.207 m ahead)
        suspension_stiffness: 2.4e+6        # N/m
        suspension_damping: 3.5e+4          # N s/m (catalogue damping, issue 15)
        mass: 700                          # kg, unsprung
        tyres:
          - {stiffness: 1.75e+6, damping: 5.0e+3, offset: 0}   # N/m, N s/m, m
      - body: 0                            # rear tandem group (walking beam) on one suspension
        position: 1.393                    # m rearward from the body CoG (group centre)
        suspension_stiffness: 2.0e+6        # N/m
        suspension_damping: 5.0e+4          # N s/m
        mass: 2000                         # kg, both rear axles
        pitch_inertia: 900                 # kg m^2, group pitch (~2 x 1000 kg x 0.675^2)
        tyres:
          - {stiffness: 3.5e+6, damping: 1.0e+4, offset: -0.675}  # 2nd axle: N/m, N s/m, m from centre
          - {stiffness: 3.5e+6, damping: 1.0e+4, offset: 0.675}   # 3rd axle
    motion: {direction: right_to_left, start_x: 90.0, speed: 18.0}
solver:
  dt: 0.001                       # s
