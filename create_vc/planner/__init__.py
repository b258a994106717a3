"""The offline planner: mission → workspace → roadmap (GVD) → vc-graph routes → trajectory → certificate.

The modules follow the flow: ``workspace`` and ``clearance`` (free space and c(q)), ``roadmap`` (the exact
generalized Voronoi diagram), ``vcgraph`` (critical points, cells, G^v and route search), ``profile``
(the bang-bang velocity profile), ``trajectory`` (the drivable geometry and its timing), ``shortcut``
(time-saving chords), ``planner`` (the pipeline and the cost choice) and ``plot`` (figures). Other parts
use only the names exported here and the plan file; they never reach into the stages.
"""

from create_vc.planner.planner import COSTS, Plan, narrowest, plan_mission, shortcut_trajectory

__all__ = ["COSTS", "Plan", "narrowest", "plan_mission", "shortcut_trajectory"]
