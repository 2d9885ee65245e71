"""Formation planner: candidates, feasibility, search, ranking."""
