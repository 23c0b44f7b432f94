"""Benchmark campaigns of ``scenarios/benchmarks/`` (see docs/algorithms.md).

``python -m vbi_ros.algorithms.campaigns {calibration,traffic,driveby} [-o DIR] [--quick]``
runs one campaign and writes DIR/<campaign>_{results,ground_truth,scores}.json.

* ``calibration``: known trucks alone at several speeds (LiveEvent, offline), BWIM with the
  model influence line and with the influence line calibrated on the first crossing of each truck.
* ``traffic``: random traffic (vbi_ros.traffic.random_traffic) over the class A road with noise.
* ``driveby``: light vehicle at 2–20 m/s over the healthy and the 20 %-stiffness-loss bridge.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from vbi_ros.algorithms.bwim import MosesBwim
from vbi_ros.algorithms.driveby import DriveByFrequency
from vbi_ros.algorithms.runner import Replay, RunReport, run_on_event, run_on_result
from vbi_ros.core.beam import build_beam
from vbi_ros.core.simulate import simulate
from vbi_ros.live.event import LiveEvent
from vbi_ros.scenario import build_config, load_scenario
from vbi_ros.scenario.build import vehicle_entry
from vbi_ros.scoring.driveby import detectability, estimates, score_driveby
from vbi_ros.scoring.score import score
from vbi_ros.sensors.catalogue import load_catalogue
from vbi_ros.traffic.catalogue import load_catalogue as load_vehicle_catalogue
from vbi_ros.traffic.catalogue import validate_vehicle
from vbi_ros.traffic.random_traffic import (
    NO_PAYLOAD_VARIATION,
    RandomTrafficSpec,
    TruncatedNormal,
    generate,
    to_ground_truth,
)

BENCHMARKS = Path(__file__).resolve().parents[2] / "scenarios" / "benchmarks"


def _spec(name: str) -> dict[str, Any]:
    return yaml.safe_load((BENCHMARKS / name).read_text(encoding="utf-8"))  # type: ignore[no-any-return]


def _bridge_truth(config: Any) -> dict[str, Any]:
    return {"length": config.beam.length, "frequencies_hz": [float(f) for f in config.beam.frequencies_hz[:5]]}


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _run_injected(scenario: Path, entries: list[tuple[dict[str, Any], float]], algos: list[Any],
                  noise: bool, seed: int, tail: float = 3.0) -> tuple[list[RunReport], list[dict[str, Any]], Any]:
    """Queue scenario vehicle ``entries`` (with start times) into a LiveEvent of ``scenario``
    and run every algorithm over it (one pass of the engine per algorithm)."""
    loaded = load_scenario(scenario)
    config = replace(build_config(loaded), vehicles=())
    cat = load_catalogue()
    reports = []
    truth: list[dict[str, Any]] = []
    for algo in algos:
        event = LiveEvent(config, cat, seed=seed, noise=noise)
        last = 0.0
        for k, (entry, start) in enumerate(entries):
            ve = vehicle_entry(validate_vehicle(entry, f"vehicle {k}"), k, config.beam.length)
            event.queue(ve, start)
            speed = float(entry["motion"]["speed"])
            last = max(last, start + (abs(float(entry["motion"]["start_x"])) + 2 * config.beam.length + 25) / speed)
        records: list[dict[str, Any]] = []

        class _Truth:
            def samples(self, *a: Any) -> None: ...

            def axle_detection(self, d: Any) -> None: ...

            def axle_truth(self, e: Any) -> None: ...

            def vehicle(self, rec: Any) -> None:
                records.append(dict(rec))

        t0 = time.time()
        reports.append(run_on_event(algo, event, last + tail, extra_sinks=[_Truth()],
                                    progress=lambda t: _log(f"  t = {t:.0f} s ({time.time() - t0:.0f} s wall)")))
        truth = records
    return reports, truth, config


def calibration(out: Path, quick: bool = False) -> dict[str, Any]:
    spec = _spec("calibration.yaml")
    presets = load_vehicle_catalogue()
    speeds = spec["speeds"][:2] if quick else spec["speeds"]
    entries: list[tuple[dict[str, Any], float]] = []
    approach = float(spec["approach"])
    t = 0.0
    names: dict[str, list[float]] = {}
    for truck in spec["trucks"]:
        for v in speeds:
            name = f"{truck}_{v:g}"
            entries.append(({"name": name, **presets[truck],
                             "motion": {"direction": "left_to_right", "start_x": -approach, "speed": float(v)}}, t))
            t += float(spec["spacing_time"])
            names.setdefault(truck, []).append(v)
    # Known loads of the calibration trucks (first crossing of each) from the built models.
    cal: dict[str, list[float]] = {}
    for entry, _ in entries:
        truck = str(entry["name"]).rsplit("_", 1)[0]
        if not any(k.startswith(truck) for k in cal):
            model = vehicle_entry(validate_vehicle(entry, "calibration"), 0, 25.0).model
            cal[str(entry["name"])] = [float(a) for a in model.static_wheel_loads]
    algos = [MosesBwim(), MosesBwim(influence_line="calibrated", calibration=cal)]
    reports, truth, config = _run_injected(BENCHMARKS / spec["scenario"], entries, algos,
                                           bool(spec["noise"]), int(spec["seed"]))
    gt = {"vehicles": truth, "bridge": _bridge_truth(config)}
    out_doc = {"model": reports[0].as_dict(), "calibrated": reports[1].as_dict()}
    weighed = [r for r in reports[1].results if r.get("vehicle") not in cal]
    scores = {"model_influence_line": score(reports[0].results, gt),
              "calibrated_influence_line": score(weighed, gt)}
    _write(out, "calibration", out_doc, gt, scores)
    return scores


def traffic(out: Path, quick: bool = False) -> dict[str, Any]:
    spec = _spec("traffic_bwim.yaml")
    tr = spec["traffic"]
    duration = 60.0 if quick else float(tr["duration"])
    payload = TruncatedNormal(1.0, float(tr["payload_std"]), 0.6, 1.3) if tr.get("payload_std") else NO_PAYLOAD_VARIATION
    rts = RandomTrafficSpec(flow=tr["flow"], class_mix=tr["class_mix"],
                            speeds={k: TruncatedNormal(**v) for k, v in tr["speeds"].items()},
                            duration=duration, bridge_length=25.0, seed=int(spec["seed"]),
                            approach=float(tr["approach"]), min_headway=float(tr["min_headway"]),
                            default_payload=payload)
    vehicles = generate(rts, load_vehicle_catalogue())
    offset = max(0.0, -min(v.start_time for v in vehicles))
    entries = [(dict(v.entry), v.start_time + offset) for v in vehicles]
    _log(f"traffic: {len(vehicles)} vehicles over {duration:g} s")
    reports, _, config = _run_injected(BENCHMARKS / spec["scenario"], entries, [MosesBwim()],
                                       bool(spec["noise"]), int(spec["seed"]))
    truth = []
    for v in vehicles:
        g = to_ground_truth(v)
        g.pop("entry")
        g["arrival_time"] += offset
        truth.append(g)
    gt = {"vehicles": truth, "bridge": _bridge_truth(config), "time_offset": offset}
    heavy = [g for g in truth if g["gross_weight"] >= float(spec["min_gross_weight"])]
    scores = {"all_vehicles": score(reports[0].results, gt),
              "heavy_vehicles": score(reports[0].results, {"vehicles": heavy}),
              "heavy_vehicles_incl_multiple_presence": score(reports[0].results, {"vehicles": heavy},
                                                             include_multiple=True)}
    for s in scores.values():  # vehicles outside the subset are "unmatched", not errors
        s["bwim"].pop("unmatched_results", None)
    _write(out, "traffic", reports[0].as_dict(), gt, scores)
    return scores


def driveby(out: Path, quick: bool = False) -> dict[str, Any]:
    spec = _spec("driveby_campaign.yaml")
    loaded = load_scenario(BENCHMARKS / spec["scenario"])
    healthy = build_config(loaded)
    n_el = healthy.beam.n_elements
    damaged_beam = build_beam(replace(healthy.beam.spec, element_ei_factors=(float(spec["damage_ei_factor"]),) * n_el))
    damaged = replace(healthy, beam=damaged_beam)
    cat = load_catalogue()
    speeds = spec["speeds"][:3] if quick else spec["speeds"]
    docs: dict[str, Any] = {}
    scores: dict[str, Any] = {}
    for noise in spec["noise"]:
        per_state: dict[str, list[dict[str, Any]]] = {}
        for state, config in (("healthy", healthy), ("damaged", damaged)):
            results: list[dict[str, Any]] = []
            for k, v in enumerate(speeds):
                veh = healthy.vehicles[0]
                cfg = replace(config, vehicles=(replace(veh, motion=replace(veh.motion, speeds=(float(v),) * len(veh.motion.speeds))),))
                res = simulate(cfg)
                rep = run_on_result(DriveByFrequency(vehicle_frequency_hz=float(spec["vehicle_frequency_hz"])),
                                    Replay(res, cfg.beam, (veh.model,)), cat, seed=k, noise=bool(noise),
                                    model_beam=healthy.beam.spec)
                results += rep.results
            per_state[state] = results
            key = f"{state}_{'noisy' if noise else 'noise_free'}"
            docs[key] = results
            scores[key] = score_driveby(results, {"bridge": _bridge_truth(config)})
        scores[f"detectability_{'noisy' if noise else 'noise_free'}"] = detectability(
            estimates(per_state["healthy"]), estimates(per_state["damaged"]))
    gt = {"healthy": _bridge_truth(healthy), "damaged": _bridge_truth(damaged)}
    _write(out, "driveby", docs, gt, scores)
    return scores


def _write(out: Path, name: str, results: Any, truth: Any, scores: Any) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for suffix, doc in (("results", results), ("ground_truth", truth), ("scores", scores)):
        (out / f"{name}_{suffix}.json").write_text(json.dumps(doc, indent=1, default=_json_default), encoding="utf-8")


def _json_default(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return str(o)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vbi_ros.algorithms.campaigns", description=__doc__)
    parser.add_argument("campaign", choices=["calibration", "traffic", "driveby"])
    parser.add_argument("-o", "--output", default="benchmark_results", help="output folder")
    parser.add_argument("--quick", action="store_true", help="a shortened run (smoke test)")
    args = parser.parse_args(argv)
    fn = {"calibration": calibration, "traffic": traffic, "driveby": driveby}[args.campaign]
    t0 = time.time()
    scores = fn(Path(args.output), args.quick)
    print(json.dumps(_brief(scores), indent=1))
    _log(f"{args.campaign}: {time.time() - t0:.0f} s")
    return 0


def _brief(scores: Any) -> Any:
    """The headline numbers of a scores document."""
    if isinstance(scores, dict):
        out = {}
        for k, v in scores.items():
            if k in ("per_vehicle", "passes", "criteria"):
                continue
            out[k] = _brief(v)
        return out
    return scores


if __name__ == "__main__":
    sys.exit(main())
