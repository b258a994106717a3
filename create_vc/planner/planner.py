"""The planner: mission → routes (vc-method) → certified trajectory, for the `paper` or `exact` cost.

``paper`` realizes the route the paper's Type A cost picks on G^v. ``exact`` (the default) ranks the
candidate routes by the travel time of the realized trajectory: every candidate gets a cheap estimate
(the maximal profile on its raw polyline, 5 cm grid), the best few plus the paper route are realized
in full (smoothing + maximal profile), and the fastest wins. Both costs use the same trajectory
builder, and the paper and shortest routes are always realized for ``exact``, so exact is never
slower than either. ``exact`` then tries time-saving chords across open floor and a driven start turn
on the winner (create_vc.planner.shortcut) and keeps them only if the realized trajectory is faster; ``paper``
keeps the paper's trajectory rules exactly (GVD edges, corners at nodes), for reproducing its figures.
``speedgraph`` is ``exact`` whose best routes then get their shape optimized off the Voronoi edges
(create_vc.planner.optimize, issue 19); the fastest certified result wins, so it is never slower.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from create_vc.errors import InputError, PlanningError
from create_vc.mission import Mission
from create_vc.planner.certify import Certificate, certify
from create_vc.planner.clearance import PathClearance
from create_vc.planner.field import ClearanceField
from create_vc.planner.limits import CLEARANCE_SLACK_M, node_margin_s
from create_vc.planner.roadmap import Roadmap, build_roadmap, paused_gc
from create_vc.planner.shortcut import shorten_polyline
from create_vc.planner.trajectory import Trajectory, build_trajectory, estimate_travel_time
from create_vc.planner.vcgraph import Route, RouteSet, plan_routes
from create_vc.planner.workspace import Workspace
from create_vc.safety import SafetyModel

CostName = Literal["exact", "paper", "speedgraph"]
#: ``speedgraph`` is ``exact`` plus the path-shape optimization of create_vc.planner.optimize (slower).
COSTS: tuple[str, ...] = ("exact", "paper", "speedgraph")
#: Candidate routes realized in full for ``exact`` (besides the paper route), by cheap estimate.
FULL_CANDIDATES = 2
#: The shortest route gets shortcuts too when its plain time is below this × the chosen route's.
SHORTEST_SHORTCUT_RATIO = 1.25
#: Candidate routes asked of the vc-graph search on a roadmap of up to 1000 edges; fewer beyond.
CANDIDATE_ROUTES = 8


def candidate_count(n_edges: int, k_max: int = CANDIDATE_ROUTES) -> int:
    """How many candidate routes to ask for: k_max·√(1000/E), clipped to [2, k_max].

    On small roadmaps the candidates come from Yen's k-shortest paths, which costs about k × (route
    length in edges) × E log E; routes grow like √E in these worlds, so k ∝ 1/√E keeps it near-linear.
    Large roadmaps use the via-edge search (vcgraph.via_edge_routes, O(E log E) for any k). On the
    paper's missions and on random worlds, k = 2…20 chose the same route (the paper and shortest
    routes are always candidates, and each candidate only costs a cheap estimate).
    """
    k = round(k_max * math.sqrt(1000.0 / max(n_edges, 1)))
    return int(min(k_max, max(2, k)))


@dataclass(frozen=True)
class Plan:
    """A certified plan and what it was chosen against."""

    mission: Mission
    route: Route
    trajectory: Trajectory
    certificate: Certificate
    cost: str
    shortest: Trajectory | None  # the geometrically shortest route, realized with the same rules
    roadmap: Roadmap  # the connected roadmap (start and goal joined), for plotting
    workspace: Workspace
    shortest_route: Route | None = None
    routes_realized: int = 1
    routes_considered: int = 1
    #: The model the plan was certified under (None only for Plans built by hand: the paper's model).
    safety: SafetyModel | None = None
    timings_s: dict[str, float] = field(default_factory=dict, compare=False)  # s; roadmap is part of routes

    @property
    def route_points(self) -> tuple[tuple[float, float], ...]:
        """The roadmap nodes the route visits, start and goal included."""
        return self.route.nodes

    @property
    def narrowest_clearance_m(self) -> float:
        """Clearance of the narrowest passage along the final trajectory (m), see ``narrowest``."""
        return narrowest(self.trajectory)[1]

    @property
    def narrowest_point(self) -> tuple[float, float]:
        return narrowest(self.trajectory)[0]


def narrowest(trajectory: Trajectory) -> tuple[tuple[float, float], float]:
    """(where, clearance in m) of the narrowest passage: the lowest interior local minimum of c(s).

    The start and goal themselves are left out (they are often close to a wall but are not a
    passage); with no interior minimum the global minimum is used.
    """
    c, s = trajectory.clearance, trajectory.s
    k = int(c.argmin())
    if c.size >= 3:
        inside = (s[1:-1] > s[0]) & (s[1:-1] < s[-1])
        inner = np.flatnonzero((c[1:-1] <= c[:-2]) & (c[1:-1] <= c[2:]) & inside) + 1
        if inner.size:
            k = int(inner[np.argmin(c[inner])])
    x, y, _ = trajectory.pose_at_s([s[k]])[0]
    return (float(x), float(y)), float(c[k])


def _realize(
    route: Route, mission: Mission, ws: ClearanceField, safety: SafetyModel | None = None
) -> Trajectory:
    start, goal = mission.start.heading_rad, mission.goal.heading_rad
    return build_trajectory(route.polyline, ws, mission.robot, start, goal, safety=safety)


@dataclass(frozen=True)
class MarginShortfall:
    """Where a route has the least room for the localization margin, and what accuracy it would need."""

    factor: float  # largest f with f·m(s) ≤ room(s) everywhere (< 1: the model's margin does not fit)
    at: tuple[float, float]
    driven_m: float
    needed_m: float  # the localization error the robot must stay within there (room to move at all)
    model_m: float  # the model's m(s) there


def margin_shortfall(tr: Trajectory, model: SafetyModel) -> MarginShortfall:
    """The tightest point of a margin-free trajectory ``tr`` for ``model``'s localization margin.

    The robot can only move where c − m(s) > d(0⁺) (the braking distance of the speed reserve), with c the
    interval lower bound of the clearance the limit curve uses; the room there is c − d(0⁺).
    """
    s, c = tr.s, tr.clearance
    c_int = 0.5 * (c[:-1] + c[1:] - np.diff(s)) - CLEARANCE_SLACK_M
    room = c_int - float(model.braking_distance(1e-12))
    # The limit curve takes interval k's clearance at nodes k and k+1, with m where node_margin_s puts
    # it for each: the later node's (node k+1) is the larger, so it is what interval k must make room
    # for. Taking m(s[k+1]) here called a route whose limit drops to 0 one node on roomy enough.
    m = model.localization_margin(node_margin_s(s)[1:])
    ratio = np.where(m > 0.0, room / np.maximum(m, 1e-300), np.inf)
    k = int(np.argmin(ratio))
    x, y, _ = tr.pose_at_s([s[k + 1]])[0]
    return MarginShortfall(
        float(ratio[k]), (float(x), float(y)), float(s[k + 1]), float(room[k]), float(m[k])
    )


def no_room_error(
    mission: Mission, routes: list[Route], ws: ClearanceField, model: SafetyModel
) -> PlanningError | None:
    """The one-line PlanningError for routes that fail only because the localization margin leaves no
    room (None if the margin is not the reason: no route is realizable even without it)."""
    free = dataclasses.replace(model, margin_base_m=0.0, margin_per_m=0.0)
    best: MarginShortfall | None = None
    for route in routes:
        try:
            tr = _realize(route, mission, ws, free)
        except PlanningError:
            continue
        short = margin_shortfall(tr, model)
        if best is None or short.factor > best.factor:
            best = short
    if best is None or best.factor >= 1.0:
        return None
    return PlanningError(
        f"{mission.source}: no route leaves room for the localization margin: at "
        f"({best.at[0]:.3f}, {best.at[1]:.3f}), {best.driven_m:.2f} m along the route, the robot would need "
        f"localization within {best.needed_m * 1000:.0f} mm, the safety model allows for "
        f"{best.model_m * 1000:.0f} mm (m(s) = {model.margin_base_m:g} m + {model.margin_per_m:g}·s)"
    )


def default_safety(mission: Mission, cost: str = "exact") -> SafetyModel:
    """The model a plan is certified under when none is given.

    ``exact`` (the default cost, plans meant to be driven): the robot's model (SafetyModel.for_robot:
    reaction time, stream period + link latency, Create 2 speed reserve, localization margin m(s)), the
    one the executive's monitor, the script compiler and the run summary then enforce from the plan file
    (issue 13). ``paper``: the paper's model (reaction time only, perfect localization), so ``--cost
    paper`` reproduces Manor & Rimon's figures; its plans record that model and are flown under it.
    """
    if cost == "paper":
        return SafetyModel.paper(mission.robot)
    return SafetyModel.for_robot(mission.robot)


def shortcut_trajectory(
    route: Route,
    current: Trajectory,
    mission: Mission,
    fast: ClearanceField,
    ws: Workspace,
    safety: SafetyModel | None = None,
) -> Trajectory:
    """The chosen route with time-saving chords and start run (planner.shortcut), if realized faster."""
    best = current
    for poly in shorten_polyline(route.polyline, fast, ws, mission.robot, mission.start.heading_rad):
        try:
            tr = build_trajectory(
                poly, fast, mission.robot, mission.start.heading_rad, mission.goal.heading_rad, safety=safety
            )
        except PlanningError:
            continue
        if tr.travel_time_s < best.travel_time_s:
            best = tr
    return best


def plan_mission(
    mission: Mission, cost: str = "exact", k: int | None = None, safety: SafetyModel | None = None
) -> Plan:
    """Plan the mission; raises PlanningError when no route is realizable or certification fails.

    ``k`` is the number of candidate routes asked of the vc-graph (default: ``candidate_count``).
    ``safety`` is the model the limit curve, route choice and certificate use (default:
    ``default_safety(mission, cost)``). Where no route leaves room for its localization margin, the
    PlanningError says where and what localization accuracy the tightest route would need.
    Python's cyclic garbage collector is paused meanwhile (roadmap.paused_gc: a third of the time).
    """
    with paused_gc():
        return _plan_mission(mission, cost, k, safety)


def _plan_mission(mission: Mission, cost: str, k: int | None, safety: SafetyModel | None) -> Plan:
    if cost not in COSTS:
        raise InputError(f"unknown cost {cost!r}: use one of {', '.join(COSTS)}")
    model = default_safety(mission, cost) if safety is None else safety
    t0 = time.perf_counter()
    ws = Workspace.from_mission(mission)
    roadmap = build_roadmap(ws)
    t_roadmap = time.perf_counter()
    if k is None:
        k = candidate_count(len(roadmap.edges))
    routes: RouteSet = plan_routes(ws, mission.start, mission.goal, k=k, roadmap=roadmap)
    t1 = time.perf_counter()
    realized: dict[tuple[int, ...], Trajectory] = {}
    failures: list[str] = []
    fast = PathClearance(ws)  # the builder's query engine; certification uses ws itself

    def realize(route: Route) -> Trajectory | None:
        if route.edges not in realized:
            try:
                realized[route.edges] = _realize(route, mission, fast, model)
            except PlanningError as error:
                failures.append(str(error))
                return None
        return realized[route.edges]

    if cost == "paper":
        chosen = routes.paper
        tr = realize(chosen)
        if tr is None:
            raise no_room_error(mission, [chosen], fast, model) or PlanningError(
                f"{mission.source}: the paper route cannot be realized: {failures[-1]}"
            )
    else:
        estimates = sorted(
            (
                (estimate_travel_time(r.polyline, ws, mission.robot, r.clearance, safety=model), i)
                for i, r in enumerate(routes.candidates)
            ),
        )
        pool = [routes.candidates[i] for _, i in estimates[:FULL_CANDIDATES]]
        for must in (routes.paper, routes.shortest):  # so exact ≤ paper and exact ≤ shortest
            if all(r.edges != must.edges for r in pool):
                pool.append(must)
        best: tuple[float, Route, Trajectory] | None = None
        for r in pool:
            t = realize(r)
            if t is not None and (best is None or t.travel_time_s < best[0]):
                best = (t.travel_time_s, r, t)
        if best is None:  # the few best estimates all failed: try the rest in order
            for _, i in estimates[FULL_CANDIDATES:]:
                t = realize(routes.candidates[i])
                if t is not None:
                    best = (t.travel_time_s, routes.candidates[i], t)
                    break
        if best is None:
            raise no_room_error(mission, list(routes.candidates), fast, model) or PlanningError(
                f"{mission.source}: no route can be realized: {failures[-1]}"
            )
        _, chosen, tr = best
    assert tr is not None
    shortest = realize(routes.shortest)
    t2 = time.perf_counter()
    unshortened = tr
    if cost in ("exact", "speedgraph"):
        # The shortest route gets the same shortcuts, so the comparison uses the same rules and exact
        # stays no slower than it, unless it is so much slower that no shortcut could make it win
        # (shortcuts have saved at most ~12% on the missions): then it keeps the plain rules.
        plain = tr.travel_time_s
        tr = shortcut_trajectory(chosen, tr, mission, fast, ws, model)
        if shortest is not None:
            if routes.shortest.edges == chosen.edges:
                shortest = tr
            elif shortest.travel_time_s < SHORTEST_SHORTCUT_RATIO * plain:
                shortest = shortcut_trajectory(routes.shortest, shortest, mission, fast, ws, model)
                if shortest.travel_time_s < tr.travel_time_s:
                    chosen, tr, unshortened = routes.shortest, shortest, realized[routes.shortest.edges]
    if cost == "speedgraph":  # issue 19: the shape optimization; its results are certified and faster
        # Imported here: optimize imports scipy.optimize and scipy.ndimage (0.8 s CPU at CLI start,
        # issue 17), which exact and paper plans never use.
        from create_vc.planner.optimize import speedgraph_choice

        chosen, tr = speedgraph_choice(
            chosen,
            tr,
            [(r, realized[r.edges]) for r in routes.candidates if r.edges in realized],
            lambda r, t: shortcut_trajectory(r, t, mission, fast, ws, model),
            mission,
            ws,
            fast,
            model,
        )
    t3 = time.perf_counter()
    certificate = certify(tr, ws, mission.robot, fast=fast, safety=model)
    if not certificate.ok and tr is not unshortened:  # never expected; the plain route is the fallback
        tr = unshortened
        certificate = certify(tr, ws, mission.robot, fast=fast, safety=model)
    if not certificate.ok:
        raise PlanningError(
            f"{mission.source}: the planned trajectory fails certification: {certificate.violations[0]}"
        )
    return Plan(
        mission=mission,
        route=chosen,
        trajectory=tr,
        certificate=certificate,
        cost=cost,
        shortest=shortest,
        roadmap=routes.connected.roadmap,
        workspace=ws,
        shortest_route=routes.shortest,
        routes_realized=len(realized),
        routes_considered=len(routes.candidates),
        safety=model,
        timings_s={
            "roadmap": t_roadmap - t0,
            "routes": t1 - t0,
            "trajectory": t2 - t1,
            "shortcut": t3 - t2,
            "certify": time.perf_counter() - t3,
        },
    )
