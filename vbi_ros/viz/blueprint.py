"""The default Rerun blueprint of a vehicle-bridge recording.

Layout, top to bottom:

1. ``Elevation``: a 2D view of ``/elevation/**`` (bridge, road, vehicles; positive up via the
   ``elevation`` transform), with the vertical scale in its title.
2. Bridge sensors: one TimeSeriesView per channel group (displacement, acceleration, bending
   moment in the first tab; velocity, rotation, shear and the quasi-static channels in
   further tabs when present).
3. Vehicles: contact forces of every vehicle in one plot, and a tab per vehicle with its DOF
   displacements (plus DOF accelerations when present), and the info text. A live stream
   shows, in both, the vehicles on the bridge and the latest ones gone
   (:func:`vehicles_in_view`).

Entity paths follow :mod:`vbi_ros.viz.rerun_log`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import rerun.blueprint as rrb

from vbi_ros.viz.rerun_log import ELEVATION, GROUP_UNITS, TIMELINE

T = TypeVar("T")

LIVE_VEHICLES = 8
"""Vehicles a live blueprint shows at most, unless more are on the bridge at once
(:func:`vehicles_in_view`)."""


def vehicles_in_view(vehicles: Sequence[tuple[T, bool]], limit: int = LIVE_VEHICLES) -> list[T]:
    """The vehicles a live blueprint shows, of ``(vehicle, gone)`` in the order they came: every
    one still streaming, and the latest gone ones while fewer than ``limit`` are shown. Random
    traffic brings vehicles without end, and a tab per vehicle ever seen would make the layout
    (and each new vehicle's blueprint) grow with the run; a scheduled event of up to ``limit``
    vehicles keeps all of them."""
    gone = [i for i, (_, left) in enumerate(vehicles) if left]
    keep = set(gone[len(gone) - max(0, limit - (len(vehicles) - len(gone))):]) if gone else set()
    return [v for i, (v, left) in enumerate(vehicles) if not left or i in keep]


_TAB_GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Bridge response", ("displacement", "acceleration", "bending_moment", "strain")),
    ("Bridge: velocity, rotation, shear", ("velocity", "rotation", "shear")),
    ("Bridge: quasi-static", ("displacement_static", "bending_moment_static")),
)


def _group_view(group: str) -> rrb.TimeSeriesView:
    unit, title = GROUP_UNITS.get(group, ("", group))
    name = f"{title} [{unit}]" if unit else title
    return rrb.TimeSeriesView(origin=f"/sensors/{group}", name=name)


def build_blueprint(
    *,
    groups: Sequence[str],
    vehicle_keys: Sequence[str],
    vehicle_names: Sequence[str] | None = None,
    scale: float | None = None,
    with_dof_acceleration: bool = True,
    vehicle_views: Sequence[tuple[str, str]] | None = None,
) -> rrb.Blueprint:
    """Blueprint for a recording with beam channel ``groups`` and vehicles ``vehicle_keys``.

    ``vehicle_views`` are the per-vehicle plots as ``(sub-path under vehicles/<veh>/,
    title)``; default: the DOF displacements (and accelerations, ``with_dof_acceleration``).
    """
    names = list(vehicle_names) if vehicle_names is not None else list(vehicle_keys)
    title = "Elevation" + (f" (vertical ×{scale:.4g})" if scale is not None else "")
    elevation = rrb.Spatial2DView(origin="/", contents=[f"+ /{ELEVATION}/**"], name=title)

    present = set(groups)
    tabs: list[rrb.Horizontal] = []
    for tab_name, members in _TAB_GROUPS:
        views = [_group_view(g) for g in members if g in present]
        if views:
            tabs.append(rrb.Horizontal(*views, name=tab_name))
    known = {g for _, members in _TAB_GROUPS for g in members}
    extra = [_group_view(g) for g in groups if g not in known]
    if extra:
        tabs.append(rrb.Horizontal(*extra, name="Bridge: other"))

    rows: list[rrb.Container | rrb.View] = [elevation]
    shares: list[float] = [3.0]
    if tabs:
        rows.append(rrb.Tabs(*tabs, active_tab=0, name="Bridge sensors"))
        shares.append(2.0)

    vehicle_row: list[rrb.Container | rrb.View] = []
    if vehicle_keys:
        vehicle_row.append(
            rrb.TimeSeriesView(
                origin="/vehicles",
                contents=[f"+ /vehicles/{k}/contact_force/**" for k in vehicle_keys],
                name="Contact forces [N]",
            )
        )
        per_vehicle: list[rrb.Container | rrb.View] = []
        if vehicle_views is None:
            views_of = [("dof", "DOFs [m, rad]")]
            if with_dof_acceleration:
                views_of.append(("dof_acceleration", "DOF acc. [m/s², rad/s²]"))
        else:
            views_of = list(vehicle_views)
        for key, name in zip(vehicle_keys, names):
            for sub, title in views_of:
                per_vehicle.append(rrb.TimeSeriesView(origin=f"/vehicles/{key}/{sub}", name=f"{name}: {title}"))
        per_vehicle.append(rrb.TextDocumentView(origin="/info", name="Info"))
        vehicle_row.append(rrb.Tabs(*per_vehicle, active_tab=0))
    else:
        vehicle_row.append(rrb.TextDocumentView(origin="/info", name="Info"))
    rows.append(rrb.Horizontal(*vehicle_row, name="Vehicles"))
    shares.append(2.0)

    return rrb.Blueprint(
        rrb.Vertical(*rows, row_shares=shares),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        auto_views=False,
    )
