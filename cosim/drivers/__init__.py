"""The driver side: the :class:`Driver` protocol and the drivers we ship."""

from cosim.drivers.base import Action, Driver, DriverRecord
from cosim.drivers.paper import PaperDriver
from cosim.drivers.simple import PursuitDriver, ScriptedDriver

__all__ = ["Action", "Driver", "DriverRecord", "PaperDriver", "PursuitDriver", "ScriptedDriver"]
