# A year of monitoring of a Z24-like bridge (the three-span 14 + 30 + 14 m beam of
# z24_bridge.yaml): one 10-minute segment every hour (8760 segments), freezing winters (the
# bilinear stiffening below 0 °C seen on Z24, Peeters & De Roeck 2001), traffic by the clock,
# ambient vibration, and a stiffness loss at mid main span that starts in month 10
# (1 October, day 273) and grows linearly to 20 % over 30 days. The pipeline trains on the
# first 8 months (the whole temperature range, frost included). See docs/campaigns.md.
# About 4 s of one core per segment: ~10 core-hours; run it on a cluster (--scheduler).
name: z24_like
description: Z24-like bridge, one year hourly, freezing winters, damage from 1 October
bridge: z24_bridge.yaml
start: 2026-01-01T00:00:00Z
days: 365
seed: 1998
segment:
  every_hours: 1
  length: 600.0                  # s
  warmup: 20.0                   # s
  sample_rate: 50.0              # Hz
  dt: 0.0025                     # s
temperature:
  mean: 10.0                     # °C annual mean
  seasonal_amplitude: 12.0       # °C: about -2 °C mean on 20 January, 22 °C in July
  coldest_day: 20.0
  daily_amplitude: 4.0
  warmest_hour: 15.0
  weather_std: 3.0
  weather_correlation_hours: 36.0
  measurement_noise: 0.2
stiffness:
  reference_temperature: 10.0
  coefficient: -3.0e-3           # 1/°C
  freezing_temperature: 0.0      # °C
  freezing_coefficient: -3.0e-2  # 1/°C below 0 °C
  thermal_expansion: 1.0e-5      # 1/°C
ambient:
  intensity: 100.0               # N/sqrt(m)
  band: [0.5, 30.0]              # Hz
damage:
  - {type: stiffness_loss, x: 29.0, length: 6.0, fraction: 0.20, onset_day: 273.0, growth: linear, growth_days: 30.0}
traffic:
  peak_flow: {left_to_right: 600, right_to_left: 600}
sensors:
  accelerometers: [7.0, 20.0, 29.0, 38.0, 51.0]
  strain_gauges: [29.0]
shm:
  modes: 3
  training_days: 240.0
  alpha: 0.01
  consecutive: 3
  freezing_knee: 0.0
output:
  formats: [npz]
