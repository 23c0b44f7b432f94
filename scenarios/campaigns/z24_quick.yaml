# One week of the Z24-like campaign (z24_like.yaml), hourly 10-minute segments, autumn (no
# frost), with a 10 % stiffness loss over 6 m at mid main span from day 5 (step). The tests run
# a reduced form of it (shorter, sparser segments); docs/campaigns.md has the full figures.
name: z24_quick
description: Z24-like bridge, one week in September, 10 % stiffness loss at mid-span on day 5
bridge: z24_bridge.yaml
start: 2026-09-07T00:00:00Z      # a Monday
days: 7
seed: 18
segment:
  every_hours: 1
  length: 600.0                  # s
  warmup: 20.0                   # s
  sample_rate: 50.0              # Hz
  dt: 0.0025                     # s, engine step (Newmark period error 0.03 % at f1, 0.4 % at f3)
temperature:
  mean: 10.0
  seasonal_amplitude: 12.0       # °C: mid-September is near the annual mean + 9 °C
  coldest_day: 20.0
  daily_amplitude: 4.0
  warmest_hour: 15.0
  weather_std: 3.0
  weather_correlation_hours: 36.0
  measurement_noise: 0.2
stiffness:
  reference_temperature: 10.0
  coefficient: -3.0e-3           # 1/°C
  freezing_temperature: 0.0
  freezing_coefficient: -3.0e-2  # 1/°C below 0 °C
  thermal_expansion: 1.0e-5      # 1/°C
ambient:
  intensity: 100.0               # N/sqrt(m)
  band: [0.5, 30.0]              # Hz
damage:
  - {type: stiffness_loss, x: 29.0, length: 6.0, fraction: 0.10, onset_day: 5.0, growth: step}
  # other kinds (docs/campaigns.md): a support that softens, a crack of depth ratio a/h
  # - {type: support_degradation, x: 58.0, stiffness: 1.0e10, fraction: 0.9, onset_day: 5.0}
  # - {type: crack, x: 29.0, depth: 1.6, fraction: 0.3, onset_day: 5.0}
traffic:
  peak_flow: {left_to_right: 600, right_to_left: 600}
sensors:
  accelerometers: [7.0, 20.0, 29.0, 38.0, 51.0]
  strain_gauges: [29.0]
shm:
  modes: 3
  training_days: 3.0
  alpha: 0.01
  consecutive: 3
  compensation: regression       # or pca (output-only, no temperature): with pca_components: 1
output:
  formats: [npz]
