"""Step times in bounded memory: :mod:`fmu.system.step_times`, where the master that fills
them lives (this name kept for the orchestrator's callers)."""

from fmu.system.step_times import BINS_PER_DECADE, HIGH, LOW, SERIES_MAX, StepTimes

__all__ = ["BINS_PER_DECADE", "HIGH", "LOW", "SERIES_MAX", "StepTimes"]
