"""Synthetic rasters (kept in planner.synthetic so the tests need no bench import)."""

from planner.synthetic import Lot, car_park, maze

__all__ = ["Lot", "car_park", "maze"]
