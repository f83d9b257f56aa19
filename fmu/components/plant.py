"""The DART transport plant as a component (plant_dart.Plant behind the interface)."""

from __future__ import annotations

from plant_dart.plant import INPUTS, OUTPUTS, Plant

from ..component import Component, Variable


class PlantComponent(Component):
    """Joint velocity commands in; sensors and ground truth out (see plant_dart.plant)."""

    variables = tuple(
        [Variable(n, "input", size, unit, desc) for n, (size, unit, desc) in INPUTS.items()]
        + [Variable(n, "output", size, unit, desc) for n, (size, unit, desc) in OUTPUTS.items()]
        + [Variable("seed", "parameter", 1, "1", "sensor-noise seed")])

    def accepts_any_parameter(self) -> bool:
        return True  # the plant's own parameter mapping (plant_dart.params.PlantParams)

    def initialize(self) -> None:
        params = dict(self.parameters)
        seed = int(params.pop("seed", 0))
        self.plant = Plant(params)
        self._out = self.plant.reset(seed)

    def do_step(self, t: float, h: float) -> None:
        self._out = self.plant.step({k: self.inputs[k] for k in INPUTS}, h)

    def get_outputs(self) -> dict:
        return self._out

    def extra(self) -> dict:
        """Counters for the run summary."""
        return {"clipped_commands": self.plant.clipped, "limit_hits": self.plant.limit_hits,
                "dropped_at": self.plant.dropped_at}

