"""Exceptions of the co-simulation package."""


class CosimError(RuntimeError):
    """Base class of every error the co-simulation reports to a user."""


class SimulationError(CosimError):
    """SUMO could not be started or failed during a run; the message says what to check."""


class RunDirError(CosimError):
    """A run folder cannot be written (not empty without --force, or unreadable when read back)."""
