"""The offline planner: mission → workspace → roadmap (GVD) → vc-graph routes → trajectory → certificate.

The modules follow the flow: ``workspace`` and ``clearance`` (free space and c(q)), ``roadmap`` (the exact
generalized Voronoi diagram), ``vcgraph`` (critical points, cells, G^v and route search), ``smoothing``
(route polyline → lines, corner arcs, turns in place), ``shortcut`` (time-saving chords), ``limits`` (wheel
caps on arcs, spins, r_min(v), the limit curve), ``profile`` (the bang-bang velocity profile),
``trajectory`` (the geometry with its profile and timing), ``certify`` (one function per safety check),
``planner`` (the pipeline and the cost choice) and ``plot`` (figures); ``field`` names the clearance
query they share. The segment types are in create_vc.geometry. Other parts use only the names exported
here and the plan file; they never reach into the stages.
"""

from create_vc.planner.planner import COSTS, Plan, narrowest, plan_mission, shortcut_trajectory

__all__ = ["COSTS", "Plan", "narrowest", "plan_mission", "shortcut_trajectory"]
