"""Errors a DEM run reports to its user (importing them loads no numba kernel)."""


class TimeStepError(ValueError):
    """A time step above the critical step."""


class RelaxationNotConverged(RuntimeError):
    """A relaxation stage reached its step limit above the unbalanced-force ratio."""
