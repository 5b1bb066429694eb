"""Exceptions of the control package."""


class ControlError(ValueError):
    """A controller, vehicle or sonar was configured wrongly, or its weights file is unusable."""
