"""The service layer: plain functions over the API's models, shared by the HTTP routes, the
worker jobs and the CLI (docs/architecture.md). Each takes a validated request (and the
settings where caps or budgets apply) and returns the response model; a request the core
refuses raises :class:`app.convert.RequestError` (a 422), and expected outcomes are statuses.
"""

from .batch import batch
from .catalog import backends, import_robot, robot_description, robots
from .kinematics import fk, ik, pose_estimate
from .planning import PlanOutcome, check_backend, compare, plan, plan_body, simulate
from .replay import simulator_info
from .workspace import ranges, workspace

__all__ = [
    "PlanOutcome",
    "backends",
    "batch",
    "check_backend",
    "compare",
    "fk",
    "ik",
    "import_robot",
    "plan",
    "plan_body",
    "pose_estimate",
    "ranges",
    "robot_description",
    "robots",
    "simulate",
    "simulator_info",
    "workspace",
]
