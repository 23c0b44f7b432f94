"""Vehicles from anonymous axle detections, by timing alone (what a real BWIM system must do).

The detectors report only (detector id, time, position) (:class:`~vbi_ros.sensors.axle_detectors.AxleDetection`).
:class:`AxleGrouper` uses the two outermost detectors P and Q (distance d) and finds vehicles
as follows (all decisions from times):

1. **Axle pairing by speed.** A detection e at one detector and a later detection q at the
   other, dt = t_q − t_e in [d/``max_speed``, d/``min_speed``], are one axle crossing both at
   v = d/dt, travelling from e's detector to q's.
2. **Speed and spacing consistency.** A vehicle hypothesis anchored at (e, q) collects the
   following detections of both detectors in order: a detection at e's detector at t_p and one
   at q's at t_q' are the next axle when |(t_q' − t_p) − dt| ≤ ``time_tolerance`` +
   ``speed_tolerance``·dt (the same speed, hence the same axle spacing seen by both).
   Detections in between that pair with nothing are skipped.
3. **Gap threshold.** The vehicle ends where the next paired axle is more than
   ``gap_threshold`` [m] (at speed v) behind the previous one.
4. Anchors are taken earliest first (the earliest unused detection is an entry, or a false
   or unpaired detection, never an exit). Of an anchor's hypotheses (its possible partners),
   those pairing the most axles, or one fewer (one extra pair can be a coincidence), are
   kept and the earliest partner wins (vehicles in one direction do not overtake on the
   bridge: the first vehicle in leaves first; a later partner is typically an identical
   vehicle behind). Hypotheses of a single pair (a vehicle has >= 2 axles) are accepted only
   after every anchor with more.
5. **One-detector axles.** A detection left unpaired (the other detector missed it) that lies
   within exactly one vehicle's axle span at that detector, extended by the gap threshold,
   joins that vehicle (``one_sided``). A single-pair vehicle (a 2-axle vehicle with a miss) is
   accepted only at a speed within 0.8-1.25 x the median speed of the vehicles found.
   Anything else is reported as **unexplained** (false detections, vehicles one detector
   missed entirely, axles that could not be separated).

Streaming: a vehicle is released when no further axle can still join it and every detection
that could be one of its one-detector axles is decided (the data time is past its last
detection + max(``gap_threshold``/v, d/``min_speed``) + ``margin``), and every earlier anchor is
decided (its latest possible partner time, t + d/``min_speed``, has passed). Merged axles (detector dead
time), a missed axle at both detectors and vehicles closer than the gap threshold cannot be
told apart from timing: they appear as wrong axle counts or merged vehicles, which the
scoring counts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from vbi_ros.errors import ScenarioError, field_error
from vbi_ros.sensors.axle_detectors import AxleDetection


@dataclass(frozen=True)
class GroupedVehicle:
    """A vehicle found by :class:`AxleGrouper`: ``times`` = {detector: {axle index: t}}
    (0 = front axle), the paired-axle speed, the direction (+1 = towards larger x)."""

    id: str
    direction: int
    speed: float
    times: Mapping[str, Mapping[int, float]]
    paired_axles: int
    one_sided_axles: int

    @property
    def n_axles(self) -> int:
        return len({a for per in self.times.values() for a in per})

    @property
    def first_t(self) -> float:
        return min(t for per in self.times.values() for t in per.values())

    @property
    def last_t(self) -> float:
        return max(t for per in self.times.values() for t in per.values())


@dataclass
class _Det:
    d: AxleDetection
    used: bool = False


@dataclass
class _Line:
    """The grouping on one pair of detectors (``direction`` 0: both ways; ±1: one lane)."""

    detectors: Mapping[str, float]
    direction: int = 0
    gap_threshold: float = 9.0  # m
    min_speed: float = 8.0  # m/s
    max_speed: float = 50.0  # m/s
    time_tolerance: float = 0.006  # s
    speed_tolerance: float = 0.002  # relative
    margin: float = 0.2  # s
    prefix: str = "veh"
    _pending: list[_Det] = field(default_factory=list)
    _count: int = 0
    unexplained: list[AxleDetection] = field(default_factory=list)
    _speeds: list[float] = field(default_factory=list)  # speeds of the vehicles released

    def __post_init__(self) -> None:
        if len(self.detectors) < 2:
            raise ScenarioError(f"axle grouping: needs two axle detectors per lane, got {sorted(self.detectors)}")
        for name, value, ok, allowed in (
                ("gap_threshold", self.gap_threshold, self.gap_threshold > 0, "must be > 0 m"),
                ("min_speed", self.min_speed, self.min_speed > 0, "must be > 0 m/s"),
                ("max_speed", self.max_speed, self.max_speed > self.min_speed, "must be > min_speed"),
                ("time_tolerance", self.time_tolerance, self.time_tolerance >= 0, "must be >= 0 s"),
                ("speed_tolerance", self.speed_tolerance, self.speed_tolerance >= 0, "must be >= 0")):
            if not (math.isfinite(value) and ok):
                raise field_error(ScenarioError, f"axle grouping: {name}", value, allowed)
        ordered = sorted(self.detectors, key=lambda k: self.detectors[k])
        self.p, self.q = ordered[0], ordered[-1]
        self.distance = float(self.detectors[self.q] - self.detectors[self.p])
        if self.distance <= 0:
            raise ScenarioError(f"axle grouping: detectors {self.p} and {self.q} are at the same x")

    def add(self, detection: AxleDetection) -> None:
        if detection.detector in (self.p, self.q):
            self._pending.append(_Det(detection))

    @property
    def pending_from(self) -> float:
        """Time of the earliest detection not yet released in a vehicle (inf if none)."""
        return min((x.d.t for x in self._pending), default=math.inf)

    @property
    def horizon(self) -> float:
        """Longest time between the two detections of one axle [s]."""
        return self.distance / self.min_speed

    # ------------------------------------------------------------------ one pass
    def _hypothesis(self, e: _Det, q: _Det, by_det: Mapping[str, list[_Det]]) -> tuple[list[tuple[_Det, _Det]], float]:
        dt0 = q.d.t - e.d.t
        v = self.distance / dt0
        tol = self.time_tolerance + self.speed_tolerance * dt0
        ps = [x for x in by_det[e.d.detector] if not x.used and x.d.t > e.d.t]
        qs = [x for x in by_det[q.d.detector] if not x.used and x.d.t > q.d.t]
        pairs = [(e, q)]
        last = e.d.t
        resid = 0.0
        i = j = 0
        gap = self.gap_threshold / v
        while i < len(ps) and j < len(qs):
            tp, tq = ps[i].d.t, qs[j].d.t - dt0
            if min(tp, tq) - last > gap:
                break
            if abs(tp - tq) <= tol:
                pairs.append((ps[i], qs[j]))
                resid += (tp - tq) ** 2
                last = tp
                i += 1
                j += 1
            elif tp < tq:
                i += 1
            else:
                j += 1
        return pairs, resid

    def _pass(self, now: float, final: bool) -> tuple[list[tuple[GroupedVehicle, list[_Det]]], list[_Det]]:
        for x in self._pending:
            x.used = False
        self._pending.sort(key=lambda x: x.d.t)
        by_det: dict[str, list[_Det]] = {self.p: [], self.q: []}
        for x in self._pending:
            by_det[x.d.detector].append(x)
        vehicles: list[tuple[int, float, dict[str, dict[int, float]], list[_Det], float]] = []
        unpaired: list[_Det] = []
        undecided_from = math.inf
        anchors = []
        entry_only = {1: self.p, -1: self.q}.get(self.direction)
        for e in self._pending:
            if not final and e.d.t + self.horizon + self.margin > now:
                undecided_from = e.d.t
                break
            if entry_only is None or e.d.detector == entry_only:
                anchors.append(e)
            else:
                unpaired.append(e)  # an exit detection; used if it pairs with an entry
        for min_pairs in (2, 1):  # vehicles have >= 2 axles; single pairs (misses) last
            for e in anchors:
                if e.used:
                    continue
                other = self.q if e.d.detector == self.p else self.p
                lo, hi = e.d.t + self.distance / self.max_speed, e.d.t + self.horizon
                hyps = [(q, *self._hypothesis(e, q, by_det)) for q in by_det[other]
                        if not q.used and lo <= q.d.t <= hi]
                if not hyps:
                    continue
                most = max(len(h[1]) for h in hyps)
                if most < min_pairs:
                    continue
                # the earliest partner among the hypotheses pairing (nearly) the most axles:
                # one more pair can be a coincidence; the first vehicle in leaves first
                keep = [h for h in hyps if len(h[1]) >= max(min_pairs, most - 1)]
                if min_pairs == 1:
                    # a single pair (a vehicle with misses): only at a speed like the traffic's
                    speeds = sorted([v[1] for v in vehicles] + self._speeds[-50:])
                    ref = speeds[len(speeds) // 2] if speeds else None
                    if ref is not None:
                        keep = [h for h in keep if 0.8 * ref <= self.distance / (h[0].d.t - e.d.t) <= 1.25 * ref]
                        keep.sort(key=lambda h: abs(self.distance / (h[0].d.t - e.d.t) - ref))
                    if not keep:
                        continue
                    q, pairs, _ = keep[0]
                else:
                    q, pairs, _ = min(keep, key=lambda h: h[0].d.t)
                direction = 1 if self.detectors[other] > self.detectors[e.d.detector] else -1
                speed = self.distance / (sum(b.d.t - a.d.t for a, b in pairs) / len(pairs))
                times: dict[str, dict[int, float]] = {e.d.detector: {}, other: {}}
                members: list[_Det] = []
                for k, (a, b) in enumerate(pairs):
                    a.used = b.used = True
                    times[e.d.detector][k] = a.d.t
                    times[other][k] = b.d.t
                    members += [a, b]
                vehicles.append((direction, speed, times, members, 0.0))
        unpaired = [x for x in unpaired if not x.used]
        for e in anchors:
            if not e.used:
                e.used = True
                unpaired.append(e)
        # one-detector axles: unpaired detections inside exactly one vehicle's span
        leftovers: list[_Det] = []
        singles: list[list[_Det]] = [[] for _ in vehicles]
        spans = [{det: (min(ts.values()) - self.gap_threshold / speed, max(ts.values()) + self.gap_threshold / speed)
                  for det, ts in times.items()} for _, speed, times, _, _ in vehicles]
        for x in unpaired:
            inside = [k for k, sp in enumerate(spans)
                      if x.d.detector in sp and sp[x.d.detector][0] < x.d.t < sp[x.d.detector][1]]
            if len(inside) == 1:
                singles[inside[0]].append(x)
            else:
                leftovers.append(x)
        out: list[tuple[GroupedVehicle, list[_Det]]] = []
        for (direction, speed, times, members, _), extra in zip(vehicles, singles):
            entry = min(times, key=lambda d: min(times[d].values()))
            exit_ = next(d for d in times if d != entry)
            dt0 = self.distance / speed
            # axles in time order (at the entry detector), one-detector axles slotted in
            rows: list[tuple[float, int, _Det | None]] = [(times[entry][k], k, None) for k in times[entry]]
            rows += [(m.d.t if m.d.detector == entry else m.d.t - dt0, -1, m) for m in extra]
            rows.sort(key=lambda r: r[0])
            full: dict[str, dict[int, float]] = {entry: {}, exit_: {}}
            for idx, (_, k, m) in enumerate(rows):
                if m is None:
                    full[entry][idx] = times[entry][k]
                    full[exit_][idx] = times[exit_][k]
                else:
                    full[m.d.detector][idx] = m.d.t
            out.append((GroupedVehicle("", direction, speed, full, len(times[entry]), len(extra)), members + extra))
        out = [(gv, mem) for gv, mem in out if gv.first_t < undecided_from]
        return out, leftovers

    def poll(self, now: float, final: bool = False) -> list[GroupedVehicle]:
        """See :meth:`AxleGrouper.poll`."""
        vehicles, leftovers = self._pass(now, final)
        released: list[GroupedVehicle] = []
        done: set[int] = set()
        for gv, members in sorted(vehicles, key=lambda item: item[0].first_t):
            # released when no axle can join it any more and every detection that could be one
            # of its one-detector axles is decided (t + horizon has passed)
            if not final and gv.last_t + max(self.gap_threshold / gv.speed, self.horizon) + self.margin > now:
                continue
            self._count += 1
            self._speeds.append(gv.speed)
            released.append(GroupedVehicle(f"{self.prefix}{self._count:04d}", gv.direction, gv.speed, gv.times,
                                           gv.paired_axles, gv.one_sided_axles))
            done |= {id(m) for m in members}
        for x in leftovers:
            if final or x.d.t + 2 * self.horizon + self.margin < now:
                done.add(id(x))
                self.unexplained.append(x.d)
        self._pending = [x for x in self._pending if id(x) not in done]
        return released


@dataclass
class AxleGrouper:
    """Groups anonymous detections into vehicles (see the module docstring). ``lanes``
    {detector: +1 | −1 | 0} (default 0: detectors across the road, both directions): with lane
    detectors, each lane's outermost pair is grouped on its own, in its direction only."""

    detectors: Mapping[str, float]
    gap_threshold: float = 9.0  # m
    min_speed: float = 8.0  # m/s
    max_speed: float = 50.0  # m/s
    time_tolerance: float = 0.006  # s
    speed_tolerance: float = 0.002  # relative
    margin: float = 0.2  # s
    prefix: str = "veh"
    lanes: Mapping[str, int] = field(default_factory=dict)
    unexplained: list[AxleDetection] = field(default_factory=list)
    _count: int = 0

    def __post_init__(self) -> None:
        opts = dict(gap_threshold=self.gap_threshold, min_speed=self.min_speed, max_speed=self.max_speed,
                    time_tolerance=self.time_tolerance, speed_tolerance=self.speed_tolerance, margin=self.margin)
        by_lane: dict[int, dict[str, float]] = {}
        for det, x in self.detectors.items():
            by_lane.setdefault(int(self.lanes.get(det, 0)), {})[det] = float(x)
        self._lines = {lane: _Line(dets, lane, **opts) for lane, dets in sorted(by_lane.items())}  # type: ignore[arg-type]
        self._line_of = {det: lane for lane, dets in by_lane.items() for det in dets}

    def add(self, detection: AxleDetection) -> None:
        lane = self._line_of.get(detection.detector)
        if lane is not None:
            self._lines[lane].add(detection)

    @property
    def pending_from(self) -> float:
        """Time of the earliest detection not yet released in a vehicle (inf if none)."""
        return min((ln.pending_from for ln in self._lines.values()), default=math.inf)

    @property
    def horizon(self) -> float:
        return max(ln.horizon for ln in self._lines.values())

    def poll(self, now: float, final: bool = False) -> list[GroupedVehicle]:
        """Vehicles complete at data time ``now`` (all pending ones when ``final``), removed
        from the pending detections, in order of first detection; unpaired detections that can
        no longer be explained go to :attr:`unexplained`."""
        found = sorted((gv for ln in self._lines.values() for gv in ln.poll(now, final)), key=lambda g: g.first_t)
        out = []
        for gv in found:
            self._count += 1
            out.append(GroupedVehicle(f"{self.prefix}{self._count:04d}", gv.direction, gv.speed, gv.times,
                                      gv.paired_axles, gv.one_sided_axles))
        for ln in self._lines.values():
            self.unexplained += ln.unexplained
            ln.unexplained = []
        return out


def separation_accuracy(vehicles: Sequence[GroupedVehicle], truth: Sequence[Mapping[str, object]],
                        tolerance: float = 0.05) -> dict[str, object]:
    """How well ``vehicles`` reproduce the true vehicles ``truth`` (ground-truth axle events
    ``{"detector", "vehicle", "wheel", "t", "kind"}``): a grouped vehicle is **correct** when its
    detections are exactly the reported detections of one true vehicle (matched on detector
    and time within ``tolerance`` s)."""
    true_sets: dict[str, set[tuple[str, float]]] = {}
    for e in truth:
        if e.get("kind", "detected") == "detected" and e.get("vehicle"):
            true_sets.setdefault(str(e["vehicle"]), set()).add((str(e["detector"]), float(e["t"])))  # type: ignore[arg-type]
    owner: dict[tuple[str, float], str] = {k: name for name, ks in true_sets.items() for k in ks}

    def who(det: str, t: float) -> str:
        return next((owner[k] for k in owner if k[0] == det and abs(k[1] - t) <= 1e-9), "")

    correct, wrong = 0, []
    found: set[str] = set()
    for gv in vehicles:
        names = {who(det, t) for det, per in gv.times.items() for t in per.values()}
        n_det = sum(len(per) for per in gv.times.values())
        if len(names) == 1 and "" not in names:
            name = next(iter(names))
            if n_det == len(true_sets[name]):
                correct += 1
                found.add(name)
                continue
        wrong.append({"id": gv.id, "true_vehicles": sorted(n for n in names if n), "detections": n_det})
    return {"true_vehicles": len(true_sets), "grouped": len(vehicles), "correct": correct,
            "accuracy": correct / len(true_sets) if true_sets else math.nan,
            "not_separated": [n for n in true_sets if n not in found], "wrong_groups": wrong}


__all__ = ["AxleGrouper", "GroupedVehicle", "separation_accuracy"]
