"""Errors a DEM run reports to its user (importing them loads no numba kernel)."""


class TimeStepError(ValueError):
    """A time step above the critical step."""


class RelaxationNotConverged(RuntimeError):
    """A relaxation stage reached its step limit above the unbalanced-force ratio."""


class Diverged(RuntimeError):
    """The explicit scheme diverged: a position or velocity not finite, a disk far outside the specimen, or a
    disk moving more than its own radius in one step."""


class RunConflict(RuntimeError):
    """The output folder holds a state that cannot be resumed: made with another configuration or by another
    version of the code, damaged, or with parts that disagree."""
