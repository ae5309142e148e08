"""Seeded synthetic dancer and music with known answers (tests, benchmarks, sample scenes)."""

from .dancer import SynthTake
from .grid import beat_grid
from .scenarios import SCENARIOS, Scenario, make_scenario

__all__ = ["make_scenario", "Scenario", "SynthTake", "beat_grid", "SCENARIOS"]
