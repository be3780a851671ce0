"""What every floatover slave shares: variable registration, state, errors.

A slave keeps its physics in a unit from :mod:`floatover_fmu.models.units`, built at
initialization (not in ``__init__``: the FMU builder instantiates the class). Its
whole mutable state is the unit's ``snapshot()`` plus the values of its registered
variables, which is what ``fmi2GetFMUstate`` saves and ``fmi2SetFMUstate``
restores (pythonfmu's default would miss numpy arrays and unregistered
attributes). Serialization is pickle.
"""

from __future__ import annotations

import pickle

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status


class SlaveParameterError(ValueError):
    """A parameter value is out of its range; the message names it."""


class Stateless:
    """The unit of a slave with nothing to integrate (an algebraic force law)."""

    def snapshot(self):
        return None

    def restore(self, snap):
        pass


class UnitSlave(Fmi2Slave):
    """Base of the floatover slaves."""

    author = "floatover"
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.unit = None
        self._checks = []
        self._depends = {}
        self._state_names = None
        self._getters = self._setters = None

    # -- registration -------------------------------------------------------------------
    def parameter(self, name, start, description, *, positive=False, nonnegative=False):
        setattr(self, name, start)
        self.register_variable(
            Real(
                name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.tunable,
                description=description,
                start=start,
            )
        )
        self._checks.append((name, positive, nonnegative))

    def string_parameter(self, name, start, description):
        setattr(self, name, start)
        self.register_variable(
            String(
                name,
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.fixed,
                description=description,
                start=start,
            )
        )

    def input(self, name, start, description):
        setattr(self, name, start)
        self.register_variable(
            Real(
                name,
                causality=Fmi2Causality.input,
                variability=Fmi2Variability.continuous,
                description=description,
                start=start,
            )
        )

    def output(self, name, description, getter, depends=None):
        """An output computed on every read from the unit and the current inputs, so
        outputs with direct feedthrough follow inputs set after the last step.
        ``depends`` names the inputs it feeds through, written as its ``dependencies``
        in the model description's ``ModelStructure`` (``()``: none; ``None`` leaves
        the attribute out, which says it may depend on every input)."""
        self._depends[name] = None if depends is None else tuple(depends)
        self.register_variable(
            Real(
                name,
                causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.exact,
                description=description,
                getter=lambda: 0.0 if self.unit is None else getter(),
            )
        )

    # -- life cycle ---------------------------------------------------------------------
    def check_parameters(self):
        from floatover_fmu.models.systems import ParameterError, check_value

        for name, positive, nonnegative in self._checks:
            try:
                check_value(name, getattr(self, name), positive=positive, nonnegative=nonnegative)
            except ParameterError as exc:
                raise SlaveParameterError(f"parameter {exc}") from None

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self.check_parameters()
            self.unit = self.build_unit(getattr(self, "start_time", 0.0))
        except Exception as exc:  # reported through the FMI log, then re-raised as Error
            self.log(f"{self.instance_name}: initialization failed: {exc}", Fmi2Status.error)
            raise

    def build_unit(self, t0):  # pragma: no cover - abstract
        raise NotImplementedError

    def to_xml(self, model_options=None):
        """pythonfmu's model description plus each output's ``dependencies``, so a master
        knows which outputs feed inputs through (ours: the force laws) and which do not."""
        root = super().to_xml(model_options or {})
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        by_index = {i + 1: v for i, v in enumerate(self.vars.values())}
        for unknown in root.iter("Unknown"):
            var = by_index[int(unknown.get("index"))]
            depends = self._depends.get(var.name)
            if depends is not None:
                unknown.set("dependencies", " ".join(str(index[d]) for d in depends))
        return root

    # -- variable access: pythonfmu's, with the lookups made once -------------------------
    def _maps(self):
        self._getters, self._setters = {}, {}
        for vr, v in self.vars.items():
            if isinstance(v, Real):
                self._getters[vr] = v.getter
                if v.setter is not None:
                    self._setters[vr] = v.setter

    def get_real(self, vrs):
        if self._getters is None:
            self._maps()
        try:
            return [float(self._getters[vr]()) for vr in vrs]
        except KeyError as exc:
            raise TypeError(f"valueReference={exc.args[0]} is not a Real variable") from None

    def set_real(self, vrs, values):
        if self._setters is None:
            self._maps()
        try:
            for vr, value in zip(vrs, values, strict=True):
                self._setters[vr](value)
        except KeyError as exc:
            raise TypeError(f"valueReference={exc.args[0]} is not a settable Real") from None

    # -- state ----------------------------------------------------------------------------
    def _get_fmu_state(self):
        if self._state_names is None:  # the attributes behind variables with a setter
            self._state_names = [v.local_name for v in self.vars.values() if v.setter is not None]
        attrs = self.__dict__
        return {
            "unit": None if self.unit is None else self.unit.snapshot(),
            "vars": {name: attrs[name] for name in self._state_names},
        }

    def _set_fmu_state(self, state):
        self.__dict__.update(state["vars"])
        if state["unit"] is not None:
            self.unit.restore(state["unit"])

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return pickle.loads(state)
