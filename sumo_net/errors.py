"""Exceptions of the sumo_net package."""


class ScenarioError(ValueError):
    """A car park or scenario description is invalid; the message names the key, value and range."""


class NetBuildError(RuntimeError):
    """netconvert (or another SUMO file step) failed; the message includes its stderr."""
