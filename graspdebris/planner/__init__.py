"""Formation planner (issue 3): candidates, feasibility, objectives, search, plan assembly.

Entry point: ``graspdebris.planner.plan.plan_formations(debris, cfg, ...) -> PlanResult``.
"""
