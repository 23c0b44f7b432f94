# vbi_ros topic and sensor catalogue, TRAFFIC variant for long random-traffic runs: every
# vehicle publishes on the same four vehicle topics (no {name} in their templates) and each
# message names its vehicle in its frame id (<vehicle>/imu, <vehicle>/axle_accelerometers,
# <vehicle>/vehicle_state, Odometry child frame <vehicle>/front_axle). The topic set stays
# bounded however many vehicles come and go, and so does every node's memory (each topic name a
# DDS participant has seen costs it a few kB for good: benchmarks/README.md, soak).
# Otherwise identical to sensors.yaml:
# vbi_ros topic and sensor catalogue: every topic the nodes publish, with its message type,
# QoS, rate, units and noise. The bridge_solver node reads its sensor layout from here (or from
# a copy passed with the `sensors` parameter). Positions are given as fractions of the bridge
# length (x_fraction) or in metres (x); rates in Hz of sim time; noise in the signal's units.
# Field reference and the topic table: msgs_config/README.md.

publish_period: 0.05          # s of sim time gathered into one publication (batch): 20 Hz at rtf 1

clock:
  topic: /clock
  type: rosgraph_msgs/msg/Clock
  qos: clock                  # reliable, keep last 1000
  period: 0.01                # s of sim time between ticks; each message goes out after the
                              # tick at or after its last sample (10 ms: two Imu samples per topic)

bridge:
  accelerometers:
    type: sensor_msgs/msg/Imu           # one message per sample and sensor (REP-145)
    topic: /bridge/accelerometers/{id}/imu
    qos: sensor_stream                  # reliable, keep last 1000
    unit: m/s^2                         # linear_acceleration.z, gravity included
    rate: 200.0
    noise_density: 2.5e-4               # m/s^2/sqrt(Hz)  (about 25 ug/sqrt(Hz), MEMS SHM grade)
    bias: 0.0
    bias_random_walk: 0.0
    resolution: 1.0e-6                  # m/s^2
    sensors:
      - {id: acc_l4, x_fraction: 0.25}
      - {id: acc_l2, x_fraction: 0.5}
      - {id: acc_3l4, x_fraction: 0.75}
  strain_gauges:
    type: trajectory_msgs/msg/JointTrajectory   # named channels, several samples per message
    topic: /bridge/strain
    qos: sensor_stream
    unit: m/m                           # positive in tension
    rate: 512.0
    noise_density: 5.0e-8               # strain/sqrt(Hz) (about 1 microstrain RMS at 512 Hz)
    bias: 0.0
    bias_random_walk: 0.0
    resolution: 1.0e-8
    gauge_length: 0.1                   # m, averaged over the gauge
    neutral_axis_distance: 0.8          # m below the neutral axis (soffit gauges)
    sensors:
      - {id: sg_l4, x_fraction: 0.25}
      - {id: sg_l2, x_fraction: 0.5}
      - {id: sg_3l4, x_fraction: 0.75}
  displacements:
    type: trajectory_msgs/msg/JointTrajectory
    topic: /bridge/displacement
    qos: sensor_stream
    unit: m                             # positive up
    rate: 100.0
    noise_density: 1.0e-6               # m/sqrt(Hz)
    bias: 0.0
    bias_random_walk: 0.0
    resolution: 1.0e-7
    sensors:
      - {id: lvdt_l2, x_fraction: 0.5}
  axle_detectors:                       # optional group (default: these two detectors, no jitter)
    type: std_msgs/msg/String           # anonymous JSON per detection: {detector, t, x} (no vehicle, no wheel)
    topic: /bridge/axle_detections
    qos: sensor_stream
    unit: s                             # t = crossing time [s of sim time]
    timing_jitter: 1.0e-3               # s, Gaussian standard deviation (noise on)
    miss_probability: 0.0               # probability that a wheel crossing is not reported (noise on)
    false_rate: 0.0                     # false detections per s and detector, Poisson (noise on)
    min_separation: 0.0                 # s, dead time: a crossing closer than this to the previous
                                        # detection of the detector is merged into it (always)
    sensors:
      - {id: ad_left, x: 1.0}           # 1 m from the left support
      - {id: ad_right, x_from_right: 1.0}   # 1 m before the right support

vehicles:
  imu:
    type: sensor_msgs/msg/Imu           # body IMU at the first body's centre of gravity
    topic: /vehicles/imu                # shared: frame_id <vehicle>/imu
    qos: sensor_stream
    unit: m/s^2 and rad/s               # linear_acceleration.z (gravity included), angular_velocity.y
    rate: 200.0
    noise_density: 2.5e-4               # m/s^2/sqrt(Hz)
    gyro_noise_density: 1.0e-4          # rad/s/sqrt(Hz)
    bias: 0.0
    bias_random_walk: 0.0
    resolution: 0.0
  axle_accelerometers:
    type: trajectory_msgs/msg/JointTrajectory   # channels axle1..axleN, gravity included
    topic: /vehicles/axle_acceleration  # shared: frame_id <vehicle>/axle_accelerometers
    qos: sensor_stream
    unit: m/s^2
    rate: 200.0
    noise_density: 2.5e-4
    bias: 0.0
    bias_random_walk: 0.0
    resolution: 0.0
  odometry:                             # the vehicle's own odometry/GNSS, one message per sample (live, offline
    type: nav_msgs/msg/Odometry         # paths and bags alike): pose.pose.position.x = front axle
    topic: /vehicles/odometry           # shared: child_frame_id <vehicle>/front_axle; x along the road [m], twist.twist.linear.x = speed [m/s]
    qos: sensor_stream
    unit: m, m/s
    rate: 10.0
    position_noise: 0.5                 # m, Gaussian standard deviation (noise on)
    speed_noise: 0.05                   # m/s, Gaussian standard deviation (noise on)

ground_truth:
  vehicle_state:
    type: trajectory_msgs/msg/JointTrajectory   # channels x, speed, contact_force_1..N (noise free)
    topic: /ground_truth/vehicles       # shared: frame_id <vehicle>/vehicle_state
    qos: sensor_stream
    unit: m, m/s, N
    rate: 100.0
  bridge_shape:
    type: trajectory_msgs/msg/JointTrajectory   # one point per publication: nodal displacements
    topic: /ground_truth/bridge/deflection
    qos: sensor_stream
    unit: m
    rate: 20.0
  markers:
    type: visualization_msgs/msg/MarkerArray    # deflected bridge and vehicles for Foxglove 3D
    topic: /ground_truth/markers
    qos: sensor_stream
    rate: 20.0                                  # Hz of sim time
    max_wall_rate: 0.0                          # per wall second at most (0 = no limit; e.g. 30 to
                                                # thin live-only views of runs far faster than real time)
    deflection_scale: 200.0
  vehicles_list:
    type: std_msgs/msg/String                   # JSON, one message per vehicle that entered
    topic: /ground_truth/vehicle_list
    qos: latched                                # reliable, transient local, keep last 1000
  run_info:
    type: std_msgs/msg/String                   # JSON, once at start-up: scenario, clock epoch
    topic: /ground_truth/run_info               # (ISO 8601 and ns), dt, clock period
    qos: latched
  axle_detections:
    type: std_msgs/msg/String                   # JSON truth of every detector event: {detector, vehicle,
    topic: /ground_truth/axle_detections        # wheel, t, x, kind (detected|missed|merged|false), t_true}
    qos: sensor_stream
  wheel_liftoff:
    type: std_msgs/msg/String                   # JSON wheel lift-off events (live): {event: lift|land|summary,
    topic: /ground_truth/wheel_liftoff          # vehicle, vehicle_id, t, wheel...}; force < 0 or airborne
    qos: sensor_stream
    unit: s, N

traffic:
  inject:
    type: std_msgs/msg/String                   # JSON vehicle injections (traffic -> bridge_solver)
    topic: /traffic/inject
    qos: latched
  ground_truth:
    type: std_msgs/msg/String                   # JSON ground truth of every vehicle sent
    topic: /traffic/ground_truth
    qos: latched

diagnostics:
  type: diagnostic_msgs/msg/DiagnosticArray
  topic: /diagnostics
  qos: diagnostics                              # reliable, keep last 10
  period_wall: 1.0                              # s of wall time
