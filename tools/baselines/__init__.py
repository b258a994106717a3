"""Baselines the vc-method is measured against: DWA, the shortest roadmap route and a near-optimal search.

They share the mission format, the robot limits and the braking rule c(q) ≥ d(v) with the planner.
"""
