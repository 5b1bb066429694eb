"""The world side: SUMO through one adapter, traffic, the ego's body and sensors, end conditions."""

from cosim.world.observation import OUTCOMES, Context, Events, Observation, OtherCars
from cosim.world.sim import ParkingSim

__all__ = ["OUTCOMES", "Context", "Events", "Observation", "OtherCars", "ParkingSim"]
