"""Long-term monitoring campaigns (issue 18): a bridge followed for days to a year, one
segment of sensor records every hour, with the environment (temperature), ambient vibration,
traffic that follows the clock and damage that starts on a date, plus a scored reference SHM
pipeline (SSI-COV, temperature compensation by regression or PCA, Hotelling T² novelty). See docs/campaigns.md.

Modules: :mod:`.environment` (temperature, E(T), thermal strain), :mod:`.ambient` (random
nodal forces and the bridge's modal response to them), :mod:`.damage` (zone, global, support
and crack damage with onset and growth laws), :mod:`.traffic` (hour-of-day / day-of-week
flow), :mod:`.spec` (campaign YAML),
:mod:`.segment` (one segment), :mod:`.run` (the campaign, local pool or Dask, resumable),
:mod:`.oma` (SSI-COV), :mod:`.pca` (output-only compensation), :mod:`.shm` (compensation,
novelty, scores), :mod:`.plots`.
"""
