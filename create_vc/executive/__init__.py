"""The real-time executive: drives a certified plan on the robot, stream-clocked, with a safety monitor.

``execute(create, ref, mission, clearance_at=...)`` runs one mission; ``ReferencePath`` turns a plan's
segments into the path the loop tracks. See executive.py for the phases and the stop rules.
"""

from create_vc.executive.executive import RunOptions, RunResult, execute, speed_limits
from create_vc.executive.reference import ReferencePath
from create_vc.executive.tracking import TrackingGains

__all__ = ["ReferencePath", "RunOptions", "RunResult", "TrackingGains", "execute", "speed_limits"]
