"""Error types. Every library failure a user can cause is a GraspDebrisError whose
message names the file, key or value and says what is wrong (one line)."""


class GraspDebrisError(Exception):
    """Base class: the CLI prints ``Error: <message>`` and exits 1."""


class MeshError(GraspDebrisError):
    """A mesh file cannot be read or is not a usable debris model."""


class ConfigError(GraspDebrisError):
    """A config file or value is malformed, unknown or out of range."""


class FormationError(GraspDebrisError):
    """A formation or plan file is malformed or does not fit the mesh."""


class PlanningError(GraspDebrisError):
    """The planner found no feasible or no force-closure formation."""


class SimulationError(GraspDebrisError):
    """A scene cannot be built or simulated."""


class UsageError(GraspDebrisError):
    """A command-line value is out of range (exit code 2)."""


class OutputError(GraspDebrisError):
    """An output file or folder cannot be written."""
