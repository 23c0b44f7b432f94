# Random-traffic BWIM campaign (python -m vbi_ros.algorithms.campaigns traffic): about 100+
# vehicles over the class A road of bridge_class_a.yaml, realistic sensor noise
# (msgs_config/sensors.yaml: ~1 microstrain RMS strain noise, 1 ms axle-detector jitter),
# generated with vbi_ros.traffic.random_traffic and stepped offline with LiveEvent.
scenario: bridge_class_a.yaml
noise: true
seed: 7
traffic:
  flow: {left_to_right: 600.0, right_to_left: 300.0}   # veh/h
  class_mix: {car: 0.4, rigid_truck_2axle: 0.25, rigid_truck_3axle: 0.15, articulated_truck_5axle: 0.2}
  speeds:                                # m/s, truncated normal
    car: {mean: 25.0, std: 2.5, minimum: 18.0, maximum: 33.0}
    rigid_truck_2axle: {mean: 22.0, std: 2.0, minimum: 15.0, maximum: 27.0}
    rigid_truck_3axle: {mean: 22.0, std: 2.0, minimum: 15.0, maximum: 27.0}
    articulated_truck_5axle: {mean: 22.0, std: 2.0, minimum: 15.0, maximum: 27.0}
  payload_std: 0.1                       # payload factor ~ N(1, 0.1^2) truncated to [0.6, 1.3]
  duration: 420.0                        # s of arrivals
  approach: 50.0                         # m
  min_headway: 2.0                       # s
# COST 323 classes concern vehicles > 3.5 t (vbi_ros.scoring.bwim.MIN_GROSS_WEIGHT)
axle_detectors:                          # field-like detectors (catalogue overrides, noise on)
  miss_probability: 0.02                 # per wheel crossing
  false_rate: 0.005                      # per s and detector
  min_separation: 0.01                   # s dead time (a 1.1 m tandem at 27 m/s is 41 ms apart)
  sensors:                               # one pair of detectors per lane (direction), as on a real site
    - {id: ad_left_l2r, x: 1.0, lane: left_to_right}
    - {id: ad_right_l2r, x_from_right: 1.0, lane: left_to_right}
    - {id: ad_left_r2l, x: 1.0, lane: right_to_left}
    - {id: ad_right_r2l, x_from_right: 1.0, lane: right_to_left}
cost323:                                 # test conditions of the campaign (COST 323)
  test_conditions: R2                    # full reproducibility: random traffic
  environment: I
