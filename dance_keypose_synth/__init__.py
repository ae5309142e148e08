"""Seeded synthetic dancer and music with known answers (tests, benchmarks, sample scenes)."""

from .dancer import SynthTake
from .grid import beat_grid
from .scenarios import DEFAULT_DRIFT, SCENARIOS, Scenario, make_scenario

#: Version of the generator's output: bump it whenever the same call can give different motion,
#: music or truth (the sample scenes record it; ``tests/test_sample_scenes.py`` asks for
#: ``make scenes`` when it differs). History: 1 = the first versioned generator (make_scenario
#: gained ``drift=``; the same calls as before give the same output); 2 = the dancer's rotations and
#: forward kinematics are the core's (``core/rotations.py``; positions agree with 1 to 1e-15 m).
GENERATOR_VERSION = 2

__all__ = ["make_scenario", "Scenario", "SynthTake", "beat_grid", "SCENARIOS", "DEFAULT_DRIFT",
           "GENERATOR_VERSION"]
