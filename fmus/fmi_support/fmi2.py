"""The FMI 2.0 adapter: a :class:`~.guard.GuardedSlave` as a pythonfmu 0.7 ``Fmi2Slave``.

The FMU's entry module defines ``class <Model>(ModelSlave, Fmi2Adapter)``: the model's
declarations and checked calls come first in the method order, this adapter gives them
pythonfmu's variable registration, the FMI 2.0 model description and the FMI 2.0 call names.
"""

from __future__ import annotations

from functools import partial
from typing import Any, ClassVar
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from .guard import Declared
from .model_description import complete_model_description

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
              "output": Fmi2Causality.output}
_INITIAL = {"parameter": Fmi2Initial.exact, "input": None, "output": Fmi2Initial.calculated}


class Fmi2Adapter(Fmi2Slave):
    """pythonfmu 0.7 side of a guarded slave (see the module docstring)."""

    FMI: ClassVar[str] = "fmi2"
    _ERROR_STATUS: ClassVar[Any] = Fmi2Status.error
    _WARNING_STATUS: ClassVar[Any] = Fmi2Status.warning

    def _register_variables(self) -> None:
        start, stop, step = self.DEFAULT_EXPERIMENT
        self.default_experiment = DefaultExperiment(start, stop, step)
        for p in self.PARAMETERS:
            self._register_one(p.name, p.type, "parameter", p.description)
        for s in self.INPUTS:
            self._register_one(s.name, "Real", "input", s.description)
        for s in self.OUTPUTS:
            self._register_one(s.name, "Real", "output", s.description)

    def _register_one(self, name: str, type_: str, kind: str, description: str) -> None:
        values = self._values
        variability = Fmi2Variability.fixed if kind == "parameter" else (
            Fmi2Variability.continuous if type_ == "Real" else Fmi2Variability.discrete
        )
        # getters/setters bound to the value dict, not to self: no reference cycle, so a
        # freed or reset instance is released at once (instantiate/free loops do not grow)
        var = _TYPES[type_](
            name, causality=_CAUSALITY[kind], variability=variability,
            initial=_INITIAL[kind], description=description,
            getter=partial(values.__getitem__, name), setter=partial(values.__setitem__, name),
        )
        self.register_variable(var)
        self._by_vr[var.value_reference] = Declared((name,), kind, type_)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description, completed (units, structure, capabilities)."""
        root = super().to_xml(model_options or {})
        inputs, outputs = self.INPUTS, self.OUTPUTS
        params = self.PARAMETERS
        units = {s.name: s.unit for s in (*inputs, *outputs)}
        units.update({p.name: p.unit for p in params if p.unit and p.type == "Real"})
        bounds = {v.name: (v.min, v.max) for v in (*params, *inputs)
                  if (v.min, v.max) != (None, None)}
        feedthrough = self.FEEDTHROUGH
        deps = {s.name: tuple(feedthrough.get(s.name, ())) for s in outputs}
        return complete_model_description(
            root, units=units, bounds=bounds, output_dependencies=deps,
            default_experiment=self.DEFAULT_EXPERIMENT,
            description=self.DESCRIPTION,
        )

    def do_step(self, current_time: float, step_size: float) -> bool:
        """``fmi2DoStep``: False (``fmi2Discard``, made ``fmi2Error`` by the shim) on refusal."""
        self._end_requested = ""
        ok = self._checked_step(current_time, step_size)
        if ok and self._end_requested:  # FMI 2.0 cannot ask the host to stop
            self.log(f"{self.instance_name}: t = {self._time:.9g} s: the model asks to end "
                     f"the simulation ({self._end_requested}); FMI 2.0 has no way to say so",
                     Fmi2Status.warning)
        return ok

    def _exchange(self, vin: list[int], values: list[float], current_time: float,
                  step_size: float, vout: list[int]) -> tuple[bool, Any] | None:
        """``set_real(vin, values)``, :meth:`do_step` and ``_output_array(vout)`` in one call,
        for a host in process (issue 14): the same checks, values and messages. None, with
        nothing done, where they must be made one by one (:meth:`_exchange_ready`); else
        ``(ok, vector)``: what ``do_step`` returned and, after a step that was ok, the outputs
        as ``_output_array`` gives them (None: read them with ``get_real``)."""
        try:
            floats = list(map(float, values))
        except (TypeError, ValueError):
            return None
        names = self._exchange_ready(vin, floats, current_time, step_size, vout)
        if names is None:
            return None
        # set_real, then do_step after its checks (passed in _exchange_ready)
        got = self._exchange_step(names, floats, current_time, step_size)
        if got[0] and self._end_requested:  # FMI 2.0 cannot ask the host to stop
            self.log(f"{self.instance_name}: t = {self._time:.9g} s: the model asks to end "
                     f"the simulation ({self._end_requested}); FMI 2.0 has no way to say so",
                     Fmi2Status.warning)
        return got

    def get_real(self, vrs: list[int]) -> list[float]:
        """Values of Real variables."""
        return self._get(vrs, "Real")

    def get_integer(self, vrs: list[int]) -> list[int]:
        """Values of Integer variables."""
        return self._get(vrs, "Integer")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """Values of Boolean variables."""
        return self._get(vrs, "Boolean")

    def get_string(self, vrs: list[int]) -> list[str]:
        """Values of String variables."""
        return self._get(vrs, "String")

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """Set Real inputs or parameters (checked: finite, within bounds, right phase)."""
        self._set(vrs, values, "Real")

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """Set Integer parameters."""
        self._set(vrs, values, "Integer")

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """Set Boolean parameters."""
        self._set(vrs, values, "Boolean")

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """Set String parameters."""
        self._set(vrs, values, "String")
