"""The DART transport plant as a component (plant_dart.Plant behind the interface)."""

from __future__ import annotations

import numpy as np

from plant_dart.events import parse_events
from plant_dart.params import PlantParams
from plant_dart.plant import INPUTS, OUTPUTS, Plant

from ..component import Component, Variable, as_law_kwargs, law_parameters

_DOC = {
    "time_step": ("s", "DART time step"),
    "substeps": ("1", "DART steps per plant step"),
    "gravity": ("m/s2", "gravitational acceleration, along -z"),
    "lcp_solver": ("1", "contact solver: 'dantzig' (DART's boxed LCP) or 'fbf' (isotropic cone)"),
    "box_mass": ("kg", "mass of the box"),
    "box_size": ("m", "box edges along x, y, z; the pads grip the faces normal to y"),
    "box_position": ("m", "initial centre of the box, world"),
    "mu": ("1", "pad-box friction coefficient"),
    "table": ("1", "a table under the box at the start"),
    "table_mu": ("1", "table-box friction coefficient"),
    "pad_size": ("m", "pad contact rectangle (along box x, along z)"),
    "pad_stiffness": ("N/m", "normal compliance of each pad"),
    "pad_damping": ("N.s/m", "normal damping of each pad"),
    "pad_shear_stiffness": ("N/m", "tangential compliance of each pad"),
    "pad_shear_damping": ("N.s/m", "tangential damping of each pad"),
    "pad_tilt_stiffness": ("N.m/rad", "rotational compliance about the pad's x and y"),
    "pad_tilt_damping": ("N.m.s/rad", "rotational damping about the pad's x and y"),
    "pad_preload": ("N", "pad spring force at the start"),
    "base_offset": ("m", "each arm base at (base_x, +-base_offset, base_z)"),
    "base_x": ("m", "arm bases' x"),
    "base_z": ("m", "arm bases' z"),
    "base_pitch": ("rad", "rotation of both bases about the world y axis"),
    "ft_force_noise": ("N", "standard deviation of each F/T force channel"),
    "ft_torque_noise": ("N.m", "standard deviation of each F/T torque channel"),
    "ft_bias": ("N|N.m", "bias added to every F/T reading"),
    "ft_rate": ("Hz", "F/T sample rate; readings are held between samples"),
    "encoder_noise": ("rad", "standard deviation of each joint position reading"),
    "camera_rate": ("Hz", "camera frame rate"),
    "camera_noise": ("m", "standard deviation of each camera position channel"),
    "camera_latency": ("s", "from capture to the frame being available"),
    "drop_slip": ("m", "slip relative to a pad that counts as dropped"),
    "joint_velocity_scale": ("1", "the arms' joint speed limits (Gen3's) times this"),
}


_SHAPES = {name: (size,) for name, (size, _u, _d) in INPUTS.items()}


class PlantComponent(Component):
    """Joint velocity commands in; sensors and ground truth out (see plant_dart.plant).

    Parameters are PlantParams' fields and ``seed``; ``events`` (a list of tables, see
    plant_dart.events) is given in an FMU's JSON ``parameters``.
    """

    kind = "plant"

    variables = tuple(
        [Variable(n, "input", size, unit, desc) for n, (size, unit, desc) in INPUTS.items()]
        + [Variable(n, "output", size, unit, desc) for n, (size, unit, desc) in OUTPUTS.items()]
        + [Variable("seed", "parameter", 1, "1", "sensor-noise seed", start=0, type="integer")]
    ) + law_parameters(PlantParams, _DOC)

    def accepts_any_parameter(self) -> bool:
        return True  # PlantParams.from_mapping checks the names (events is not declared)

    @classmethod
    def check_parameters(cls, parameters: dict) -> None:
        """Names and values as the plant checks them, and the events, without DART."""
        params = as_law_kwargs(parameters)
        seed = params.pop("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ValueError(f"plant: seed must be an integer, got {seed!r}")
        parse_events(PlantParams.from_mapping(params).events)

    def initialize(self) -> None:
        params = as_law_kwargs(self.parameters)
        seed = int(params.pop("seed", 0))
        self.plant = Plant(params)
        self._out = self.plant.reset(seed)

    def set_inputs(self, values: dict) -> None:
        """Both joint velocity commands, float arrays of their sizes, are taken as they are
        (the plant checks their values at its step); anything else gets the general checks."""
        if values.keys() == INPUTS.keys() and all(
                [type(v) is np.ndarray and v.dtype == float and v.shape == _SHAPES[k]
                 for k, v in values.items()]):
            self._inputs.update(values)
        else:
            super().set_inputs(values)

    def do_step(self, t: float, h: float) -> None:
        self._out = self.plant.step(self._inputs, h)

    def get_outputs(self) -> dict:
        return self._out

    def law_state(self) -> dict:
        return {"plant": self.plant.get_state()}

    def set_law_state(self, state: dict) -> None:
        self.plant.set_state(state["plant"])

    def extra(self) -> dict:
        """Counters for the run summary (the drop time it reads from the ``dropped`` output)."""
        return {"clipped_commands": self.plant.clipped, "limit_hits": self.plant.limit_hits}
