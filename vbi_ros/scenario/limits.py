"""Every limit on what a scenario (sweep, vehicle preset) file may ask for, in one place.

They keep a hostile or mistaken input from running for minutes or exhausting memory: a file
that breaks one gets a one-line :class:`~vbi_ros.errors.ScenarioError` naming the limit
before any large allocation. Documented in ``scenarios/README.md`` ("Limits").
"""

from __future__ import annotations

from vbi_ros.errors import SHOWN_VALUE_CHARS

MAX_FILE_BYTES = 1 << 20
"""Size of a scenario, sweep or vehicle-preset file [bytes] (1 MiB; the shipped ones are a
few kB)."""

MAX_YAML_NODES = 50_000
"""YAML nodes (scalars, lists, mappings) in one document, an alias counting as many nodes as
the value it repeats (so a 'billion laughs' document is refused as soon as it exceeds this)."""

MAX_YAML_DEPTH = 40
"""Nesting levels of lists and mappings, through aliases too (a scenario needs about 8)."""

MAX_INTEGER_DIGITS = 100
"""Digits of one YAML integer."""

MAX_NAME_CHARS = 100
"""Characters of a scenario ``name`` (it is also the default output file name)."""

MAX_PROFILE_SAMPLES = 50_000_001
"""Samples of one road profile, generated (``length``/``dx`` at most 5e7 steps) or read from a
``.npz`` file (checked on the sizes stored in the file, before anything is decompressed)."""

MAX_PROFILE_CSV_BYTES = 64 << 20
"""Size of a ``.csv`` profile file [bytes] (64 MiB, about two million rows)."""

MAX_STEPS = 10_000_000
"""Time steps of one offline run (``vbi-ros simulate``, a sweep run): about 2.8 h of
simulated time at dt = 1 ms."""

MAX_RUN_BYTES = 32 << 30
"""Estimated memory of one offline run [bytes] (32 GiB), whatever the machine has."""

MEMORY_FRACTION = 0.8
"""An offline run may also use at most this fraction of the memory the machine has available
when it starts (``MemAvailable`` of ``/proc/meminfo``)."""

__all__ = [
    "MAX_FILE_BYTES", "MAX_INTEGER_DIGITS", "MAX_NAME_CHARS", "MAX_PROFILE_CSV_BYTES",
    "MAX_PROFILE_SAMPLES", "MAX_RUN_BYTES", "MAX_STEPS",
    "MAX_YAML_DEPTH", "MAX_YAML_NODES", "MEMORY_FRACTION", "SHOWN_VALUE_CHARS",
]
