"""What every floatover slave shares: variable registration, state, errors, the model
description.

A slave keeps its physics in a unit from :mod:`floatover_fmu.models.units`, built at
initialization (not in ``__init__``: the FMU builder instantiates the class). Its
whole mutable state is the unit's ``snapshot()`` plus the values of its registered
variables, which is what ``fmi2GetFMUstate`` saves and ``fmi2SetFMUstate``
restores (pythonfmu's default would miss numpy arrays and unregistered
attributes).

Serialized states (``fmi2SerializeFMUstate``) are a typed, versioned format that runs
no code when read: a magic line, a JSON header (format version, model name, GUID,
variable values, unit time and size) and the unit's state as little-endian float64.
A state from another FMU, another build or another format version is refused.

Inside an FMU this package is embedded under a name unique to the FMU and its source
(see :mod:`floatover_fmu.build`), and ``_build`` beside it records that source's hash,
the GUID and the version written into the model description.
"""

from __future__ import annotations

import json
import operator
import os
import struct
import sys
import uuid
from pathlib import Path

import numpy as np
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from floatover_fmu.models.defaults import BARGE_DATABASE, MASS_3DOF, NOMINAL, WAVE
from floatover_fmu.models.rigid import (
    DOF_SETS,
    DOF_VARIABLES,
    SIX,
    added_dofs,
    force_names,
    motion_units,
    state_names,
)
from floatover_fmu.models.scenario import Scenario
from floatover_fmu.models.systems import ParameterError, check_value
from floatover_fmu.si_units import UNITS, unit_of

try:  # written by the FMU builder into each embedded copy
    from floatover_fmu import _build as BUILD
except ImportError:  # the installed package: a development build
    BUILD = None

#: the embedded package's name inside an FMU (``floatover_fmu`` when installed)
PACKAGE = __name__.split(".")[0]
STATE_MAGIC = b"floatover-fmu-state\n"
STATE_VERSION = 1
#: the VendorAnnotations tool under which a unit declares its Hermite inputs
HERMITE_TOOL = "floatover"
#: generationDateAndTime of every build: fixed, so that builds are reproducible
GENERATION_DATE = "1980-01-01T00:00:00Z"


class SlaveParameterError(ValueError):
    """A parameter value is out of its range; the message names it."""


class StateFormatError(ValueError):
    """A serialized FMU state is not one this FMU wrote."""


class Law:
    """The unit of a slave with nothing to integrate: an algebraic force law (a
    :class:`~floatover_fmu.models.rigid.Leg` or a
    :class:`~floatover_fmu.models.systems.Mooring`), evaluated on the current inputs."""

    def __init__(self, law):
        self.law = law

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
        _rebase(self.resources)
        self.guid = uuid.UUID(_identity()[1])
        self.version = "development" if BUILD is None else BUILD.VERSION
        self.unit = None
        self._checks = []
        self._integer_checks = []
        self._maxima = {}  # a parameter's largest value (the parameter table's)
        self._minima = {}  # its least, and whether excluded (the table's)
        self._nominals = {}  # its default's size, where not 0 (the table's)
        self._depends = {}
        self._units = {}
        self._state_names = {}  # see _state_keys
        self._getters = self._setters = None
        self._positions = None  # see _output_positions
        self._hermite = []  # (value input, its derivative input)
        #: the DOF set the variables registered from now on belong to (:meth:`dof_set`)
        self._dof_set = None
        self.dof_sets = {}  # variable -> the least DOF set it is used in (None: every one)
        self._advanced = None  # (input, its rate input) of each Hermite input
        #: the values the host set of the inputs a step moved along their rates
        #: (:meth:`advance_hermite`): what reading them answers until the host sets them
        self._host_inputs = {}
        self._seen_inputs = set()  # every value reference a host has written

    # -- registration -------------------------------------------------------------------
    def dof_set(self, name):
        """The variables registered from here on are used in DOF set ``name`` and the
        larger ones (``DOF_SETS``' order), not in a smaller one: a system of a smaller set
        lists none of them among its connectors (:func:`floatover_fmu.build.ports`)."""
        self._dof_set = name

    def _register(self, kind, name, description, **kwargs):
        self.dof_sets[name] = self._dof_set
        unit = unit_of(description) if kind is Real else None
        if unit is not None:
            self._units[name] = unit
        self.register_variable(kind(name, description=description, **kwargs))

    def _fixed(self, kind, name, start, description):
        """A parameter of ``kind``, applied at initialization (so ``fixed``)."""
        setattr(self, name, start)
        self._register(
            kind,
            name,
            description,
            causality=Fmi2Causality.parameter,
            variability=Fmi2Variability.fixed,
            start=start,
        )

    def parameter(self, name, start, description, *, positive=False, nonnegative=False):
        """A Real parameter, applied at initialization (so ``fixed``); its largest value
        is the parameter table's for the scenario column of its name and unit, if any."""
        self._fixed(Real, name, start, description)
        self._checks.append((name, positive, nonnegative))
        self._maximum(name)

    def _maximum(self, name):
        """Record the parameter table's bounds of a parameter named and measured as a
        scenario column (:mod:`floatover_fmu.models.parameters`), checked at
        initialisation and declared as ``max`` (and ``min`` where the unit sets none of
        its own), and its default's size as ``nominal``. An Integer's bound beyond FMI's 32
        bits is left out."""
        from floatover_fmu.models.parameters import BY_NAME

        p = BY_NAME.get(name)
        if p is None or p.kind not in ("float", "int"):
            return
        if (p.unit if p.unit != "-" else None) != self._units.get(name):
            return  # the same name for another quantity
        if p.maximum is not None and (p.kind == "float" or p.maximum < 2**31):
            self._maxima[name] = p.maximum
        if p.minimum is not None and (p.kind == "float" or p.minimum >= -(2**31)):
            self._minima[name] = (p.minimum, p.strict)
        if p.kind == "float" and isinstance(p.default, float) and p.default:
            self._nominals[name] = abs(p.default)

    def string_parameter(self, name, start, description):
        self._fixed(String, name, start, description)

    def boolean_parameter(self, name, start, description):
        self._fixed(Boolean, name, bool(start), description)

    def integer_parameter(self, name, start, description, *, minimum=None):
        """An Integer parameter (``minimum``: the smallest value accepted; the largest as
        :meth:`parameter`'s)."""
        self._fixed(Integer, name, int(start), description)
        if minimum is not None:
            self._integer_checks.append((name, minimum))
        self._maximum(name)

    def input(self, name, start, description):
        setattr(self, name, start)
        self._register(
            Real,
            name,
            description,
            causality=Fmi2Causality.input,
            variability=Fmi2Variability.continuous,
            start=start,
        )

    def hermite(self, value, derivative):
        """Declare that this unit takes the input ``value`` over a step as the cubic
        Hermite through its values and those of the input ``derivative`` (its time
        derivative) at both ends, written into the model description's
        ``VendorAnnotations`` (tool ``floatover``): a master then measures that input's
        coupling error with the cubic's order (see ``fmus/README.md``). A unit whose outputs
        depend on them moves both along their rate inputs (``d<name>``) over a step
        (:attr:`advances_hermite`)."""
        self._hermite.append((value, derivative))

    #: whether :meth:`do_step` moves the Hermite inputs to the step's end
    #: (:meth:`advance_hermite`): units whose outputs depend on them
    advances_hermite = False
    #: the Hermite value inputs the unit's outputs depend on (None: all): a unit for every
    #: DOF set moves those of its DOFs alone
    moving = None

    def advance_hermite(self, h):
        """After a step of ``h``: each Hermite input moved along its rate input to the
        step's end (``z_barge += dz_barge h``), so the outputs that depend on it are those
        at the end, as the model description declares (``advanced="true"``): a master need
        not set the end values to read them. A host that sets the inputs anew at every
        communication point, rates or not, sees no difference."""
        if self._advanced is None:
            vr = {v.name: v.value_reference for v in self.vars.values()}
            self._advanced = [
                (n, "d" + n, vr[n])
                for pair in self._hermite
                if self.moving is None or pair[0] in self.moving
                for n in pair
            ]
        attrs, host = self.__dict__, self._host_inputs
        for name, rate, vr in self._advanced:
            if attrs[rate]:
                host.setdefault(vr, attrs[name])  # what the host set, read back as it
                attrs[name] += attrs[rate] * h

    def output(self, name, description, getter, depends=None):
        """An output computed on every read from the unit and the current inputs, so
        outputs with direct feedthrough follow inputs set after the last step.
        ``depends`` names the inputs it feeds through, written as its ``dependencies``
        in the model description's ``ModelStructure`` (``()``: none; ``None`` leaves
        the attribute out, which says it may depend on every input). Outputs are
        ``calculated`` at initialization (they follow the parameters)."""
        self._depends[name] = None if depends is None else tuple(depends)
        self._register(
            Real,
            name,
            description,
            causality=Fmi2Causality.output,
            variability=Fmi2Variability.continuous,
            initial=Fmi2Initial.calculated,
            getter=lambda: 0.0 if self.unit is None else getter(),
        )

    def shipped_file(self, path) -> Path:
        """A data file of the package, in this instance's own resources folder (a file
        of another FMU's copy may be gone)."""
        if self.resources is None:
            return Path(path)
        return Path(self.resources) / PACKAGE / "data" / Path(path).name

    # -- life cycle ---------------------------------------------------------------------
    def check_parameters(self):
        for name, minimum in self._integer_checks:
            if getattr(self, name) < minimum:
                raise SlaveParameterError(
                    f"parameter {name}={getattr(self, name)!r} must be >= {minimum}"
                )
        for name, positive, nonnegative in self._checks:
            try:
                check_value(name, getattr(self, name), positive=positive, nonnegative=nonnegative)
            except ParameterError as exc:
                raise SlaveParameterError(f"parameter {exc}") from None
        for name, (low, strict) in self._minima.items():
            value = getattr(self, name)
            if value < low or (strict and value == low):
                raise SlaveParameterError(
                    f"parameter {name}={value!r} must be {'>' if strict else '>='} {low:g} "
                    "(the scenario column's bound)"
                )
        for name, top in self._maxima.items():
            if getattr(self, name) > top:
                raise SlaveParameterError(
                    f"parameter {name}={getattr(self, name)!r} must be <= {top:g} (beyond it a "
                    "value is a mistake: the scenario column's bound)"
                )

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
        """pythonfmu's model description, completed: the build's GUID, version and a fixed
        date; SI units (``UnitDefinitions`` and ``unit`` attributes); the bounds the unit
        checks at initialisation as ``min`` (FMI's is inclusive: a parameter that must be
        positive says ``min="0"`` and 0 is refused); each output's ``dependencies``, so a
        master knows which outputs feed inputs through (ours: the force laws);
        ``InitialUnknowns`` for the calculated outputs; and ``nominal``: a parameter's
        default's size (the parameter table's), a coupling input's or output's size at the
        default wave by its unit (:data:`~floatover_fmu.models.defaults.NOMINAL`)."""
        from xml.etree.ElementTree import Element, SubElement

        root = super().to_xml(model_options or {})
        # the standard input and output derivatives, through the rate variables (the
        # loader maps them: fmus/README.md)
        names = {v.name: v.causality for v in self.vars.values()}
        cosim = root.find("CoSimulation")
        if any(c == Fmi2Causality.input and names.get("d" + n) == c for n, c in names.items()):
            cosim.set("canInterpolateInputs", "true")
        if any(c == Fmi2Causality.output and names.get(n + "_rate") == c for n, c in names.items()):
            cosim.set("maxOutputDerivativeOrder", "1")
        root.set("guid", str(self.guid))
        root.set("version", self.version)
        root.set("generationDateAndTime", GENERATION_DATE)
        used = sorted(set(self._units.values()))
        if used:
            definitions = Element("UnitDefinitions")
            for name in used:
                unit = SubElement(definitions, "Unit", {"name": name})
                SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()})
            root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
        variables = list(self.vars.values())
        minimum = {
            name: "0" for name, positive, nonnegative in self._checks if positive or nonnegative
        }
        minimum.update({name: str(int(low)) for name, low in self._integer_checks})
        for name, (low, _) in self._minima.items():  # the table's, where the unit has none
            minimum.setdefault(name, str(int(low)) if isinstance(low, int) else repr(low))
        for sv, var in zip(root.iter("ScalarVariable"), variables, strict=True):
            if var.name in self._units:
                sv.find("Real").set("unit", self._units[var.name])
            if var.name in minimum:
                next(iter(sv)).set("min", minimum[var.name])
            if var.name in self._maxima:
                top = self._maxima[var.name]
                next(iter(sv)).set("max", str(int(top)) if isinstance(top, int) else repr(top))
            nominal = self._nominals.get(var.name)
            if nominal is None and var.causality in (Fmi2Causality.input, Fmi2Causality.output):
                nominal = NOMINAL.get(self._units.get(var.name))
            if nominal is not None:
                sv.find("Real").set("nominal", repr(float(nominal)))
        index = {v.name: i + 1 for i, v in enumerate(variables)}
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        for unknown in outputs.iter("Unknown"):
            depends = self._depends.get(variables[int(unknown.get("index")) - 1].name)
            if depends is not None:
                unknown.set("dependencies", " ".join(str(index[d]) for d in depends))
        initial = SubElement(structure, "InitialUnknowns")
        for unknown in outputs.iter("Unknown"):
            SubElement(initial, "Unknown", {"index": unknown.get("index")})
        if self._hermite:
            annotations = Element("VendorAnnotations")
            tool = SubElement(annotations, "Tool", {"name": HERMITE_TOOL})
            # the schema allows one element under a Tool: the pairs go inside it
            hermite = SubElement(
                tool, "HermiteInputs", {"advanced": "true"} if self.advances_hermite else {}
            )
            for value, derivative in self._hermite:
                SubElement(hermite, "Input", {"name": value, "derivative": derivative})
            root.insert(list(root).index(root.find("ModelVariables")), annotations)
        return root

    # -- variable access: pythonfmu's, with the lookups made once -------------------------
    def _maps(self):
        self._getters, self._setters = {}, {}
        for vr, v in self.vars.items():
            if isinstance(v, Real):
                self._getters[vr] = v.getter
                if v.setter is not None:
                    self._setters[vr] = v.setter

    def _output_positions(self) -> dict:
        """``{value reference: position in OUTPUTS}`` of a slave whose ``get_real``
        answers the outputs it lists in ``OUTPUTS`` from one evaluation."""
        if self._positions is None:
            where = {v.name: v.value_reference for v in self.vars.values()}
            self._positions = {where[name]: i for i, name in enumerate(self.OUTPUTS)}
        return self._positions

    def get_real(self, vrs):
        if self._getters is None:
            self._maps()
        host = self._host_inputs
        try:
            return [float(host[vr] if vr in host else self._getters[vr]()) for vr in vrs]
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
        host = self._host_inputs
        if host:
            for vr in vrs:
                host.pop(vr, None)
        if self.tracks_inputs and not self._seen_inputs.issuperset(vrs):
            self._seen_inputs.update(vrs)  # a host's first write of some
            self.new_inputs(vrs)

    #: whether the unit learns which inputs a host writes (:meth:`new_inputs`)
    tracks_inputs = False

    def new_inputs(self, vrs):
        """With :attr:`tracks_inputs`: called when a host first writes the value references
        ``vrs`` (some of them new)."""

    # -- state ----------------------------------------------------------------------------
    def acting(self, name) -> bool:
        """Whether the input ``name`` acts on the unit as initialised (every one, unless a
        unit for several DOF sets says otherwise: another set's inputs change nothing)."""
        return True

    def _state_keys(self):
        """``(names, getter)`` of the attributes a state holds: behind every variable with
        a setter before initialisation, behind the inputs that act on the unit after it
        (the parameters are fixed from then on; an input of a DOF set the unit does not
        move in changes nothing, and keeps the value last set when a state is restored)."""
        built = self.unit is not None
        found = self._state_names.get(built)
        if found is None:
            names = [
                v.local_name
                for v in self.vars.values()
                if v.setter is not None
                and (not built or (v.causality == Fmi2Causality.input and self.acting(v.name)))
            ]
            getter = (
                operator.itemgetter(*names)
                if len(names) > 1
                else lambda d, names=names: tuple(d[n] for n in names)
            )
            found = self._state_names[built] = (names, getter)
        return found

    def _get_fmu_state(self):
        names, values = self._state_keys()
        # the values as one tuple (a unit saves its state at every step), named when read
        return {
            "unit": None if self.unit is None else self.unit.snapshot(),
            "names": names,
            "values": values(self.__dict__),
            "host": dict(self._host_inputs),
        }

    def _set_fmu_state(self, state):
        snap = state["unit"]
        if "values" in state:  # saved by this instance: its own names
            self.__dict__.update(zip(state["names"], state["values"], strict=True))
            self._host_inputs = dict(state.get("host", {}))
            if snap is not None and self.unit is not None:
                self.unit.restore(snap)
            return
        variables = state["vars"]
        if state.get("serialized"):  # read from bytes: check it fits this instance
            names = self._state_keys()[0]
            if variables.keys() != set(names):
                raise StateFormatError("FMU state: its variables are not this FMU's")
            own = None if self.unit is None else self.unit.snapshot()
            size = None if own is None else len(own[0])
            if snap is not None and size is not None and len(snap[0]) != size:
                raise StateFormatError(
                    f"FMU state has {len(snap[0])} unit values, this unit {size}"
                )
        self.__dict__.update(variables)
        self._host_inputs = dict(state.get("host", {}))
        if snap is not None and self.unit is not None:
            self.unit.restore(snap)

    # pythonfmu calls these two on the class: the identity checked is the build's
    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        snap = state["unit"]
        values = np.zeros(0) if snap is None else np.asarray(snap[0], dtype="<f8")
        model, guid = _identity()
        header = {
            "format": STATE_VERSION,
            "model": model,
            "guid": guid,
            "vars": {
                k: v if isinstance(v, str) else float(v)
                for k, v in zip(state["names"], state["values"], strict=True)
            },
            "unit": None if snap is None else {"time": float(snap[1]), "size": int(values.size)},
            "host": {str(k): float(v) for k, v in state.get("host", {}).items()},
        }
        text = json.dumps(header, allow_nan=True).encode("utf-8")
        return STATE_MAGIC + struct.pack("<Q", len(text)) + text + values.tobytes()

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        data = bytes(data)
        start = len(STATE_MAGIC) + 8
        if not data.startswith(STATE_MAGIC) or len(data) < start:
            raise StateFormatError("serialized state: not a floatover FMU state")
        (length,) = struct.unpack("<Q", data[len(STATE_MAGIC) : start])
        try:
            header = json.loads(data[start : start + length].decode("utf-8"))
            fmt, model, guid = header["format"], header["model"], header["guid"]
            variables, unit = header["vars"], header["unit"]
            host = {int(k): float(v) for k, v in header.get("host", {}).items()}
        except (ValueError, KeyError, TypeError) as exc:
            raise StateFormatError(f"serialized state: unreadable header ({exc})") from None
        if fmt != STATE_VERSION:
            raise StateFormatError(
                f"serialized state: format {fmt!r}, expected {STATE_VERSION} (another version)"
            )
        if (model, guid) != _identity():
            raise StateFormatError(
                f"serialized state belongs to {model} {guid}, not to this FMU "
                f"({' '.join(_identity())})"
            )
        if not isinstance(variables, dict) or not all(
            isinstance(v, (str, float, int)) for v in variables.values()
        ):
            raise StateFormatError("serialized state: variable values must be numbers or text")
        payload = data[start + length :]
        if unit is None:
            if payload:
                raise StateFormatError("serialized state: trailing bytes")
            return {"unit": None, "vars": variables, "host": host, "serialized": True}
        size = unit.get("size") if isinstance(unit, dict) else None
        if not isinstance(size, int) or len(payload) != 8 * size:
            raise StateFormatError(
                f"serialized state: {len(payload)} bytes of unit state, expected 8 x {size}"
            )
        values = np.frombuffer(payload, dtype="<f8").astype(float)
        return {
            "unit": (values, float(unit["time"])),
            "vars": variables,
            "host": host,
            "serialized": True,
        }


def _rebase(resources):
    """Point the embedded package's (and its imported subpackages') search paths at this
    instance's resources folder first.

    Every instance of one FMU shares its modules (same name): the first instance imported
    them from its own folder, which goes when that instance is freed (a host extracts
    each instance, or each run, to a folder of its own). A module imported later, inside
    a function (the fitting code on a cache miss), is then found in a folder that
    exists."""
    if resources is None:
        return
    root = Path(resources) / PACKAGE
    if not root.is_dir():
        return
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__path__", None)
        if path is None or not (name == PACKAGE or name.startswith(PACKAGE + ".")):
            continue
        here = str(root.joinpath(*name.split(".")[1:]))
        path[:] = [here] + [p for p in path if p != here and os.path.isdir(p)]


def _identity() -> tuple[str, str]:
    """(FMU name, GUID) of the build this copy belongs to."""
    if BUILD is None:
        return "development", str(uuid.uuid5(uuid.NAMESPACE_URL, "floatover/development"))
    return BUILD.FMU, BUILD.GUID


def mass_parameters(slave, body):
    """A rigid body's centre of gravity, radii of gyration and product of inertia as the
    parameters of ``slave``, starting at the shipped ``body``'s (``barge`` or ``deck``:
    :data:`~floatover_fmu.models.defaults.MASS_3DOF`)."""
    for axis in "xyz":
        slave.parameter(
            f"{axis}_cog", MASS_3DOF[f"{axis}_cog_{body}"], f"{body} centre of gravity {axis} [m]"
        )
    for dof in ("roll", "pitch"):
        slave.parameter(
            f"r_{dof}",
            MASS_3DOF[f"r_{dof}_{body}"],
            f"{body} {dof} radius of gyration [m]",
            nonnegative=True,
        )
    slave.parameter(
        "product_xy", 0.0, f"{body} product of inertia about its centre of gravity [kg m^2]"
    )


def order_parameters(slave, automatic_order):
    """The radiation model's order and the switch to its automatic choice; ``ssm_order``'s
    start is the order the automatic choice makes for the shipped database."""
    slave.parameter(
        "ssm_order",
        float(automatic_order),
        "radiation model order, used when ssm_order_automatic is false",
        positive=True,
    )
    slave.boolean_parameter(
        "ssm_order_automatic",
        True,
        "the radiation model order chosen by the fit (the lowest that meets its targets)",
    )


def wave_parameters(slave):
    """The wave's parameters of a barge slave: the regular wave, components, an irregular
    sea (:mod:`floatover_fmu.models.sea`: the same realisation as a monolithic run) and the
    heading."""
    slave.parameter(
        "wave_height", WAVE["wave_height"], "regular wave height H [m]", nonnegative=True
    )
    slave.parameter("wave_period", WAVE["wave_period"], "wave period T [s]", positive=True)
    slave.parameter("wave_phase", 0.0, "phase theta of f sin(omega t + theta) [rad]")
    slave.parameter(
        "force_amplitude",
        BARGE_DATABASE["force_amplitude"],
        "wave force f [N], used when force_from_wave is false",
        nonnegative=True,
    )
    slave.boolean_parameter(
        "force_from_wave", True, "the wave force from the database: |F_exc(omega)| H / 2"
    )
    slave.string_parameter(
        "wave_components",
        "",
        "wave components 'omega,amplitude,phase;...' [rad/s, m, rad] with eta = sum a "
        "cos(omega t + phase); empty: the regular wave above",
    )
    # an irregular sea (floatover_fmu.models.sea): the same realisation as a monolithic run
    slave.string_parameter(
        "sea",
        "regular",
        "regular (the wave above), jonswap, pierson_moskowitz, spectrum_file, "
        "components_file or elevation_file",
    )
    slave.parameter("hs", 0.0, "significant wave height Hs [m]", nonnegative=True)
    slave.parameter("tp", 10.0, "spectral peak period Tp [s]", positive=True)
    slave.parameter("gamma", 3.3, "JONSWAP peak enhancement factor [-]", positive=True)
    slave.integer_parameter("seed", 0, "seed of the realisation", minimum=0)
    slave.integer_parameter("n_components", 200, "wave components", minimum=1)
    slave.parameter(
        "omega_min",
        BARGE_DATABASE["omega_min"],
        "lowest frequency [rad/s], used when band_from_spectrum is false",
        positive=True,
    )
    slave.parameter(
        "omega_max",
        BARGE_DATABASE["omega_max"],
        "highest frequency [rad/s], used when band_from_spectrum is false",
        positive=True,
    )
    slave.boolean_parameter(
        "band_from_spectrum",
        True,
        "the realised band from the spectrum: its 99.9 % band clipped to the database",
    )
    slave.string_parameter("wave_file", "", "spectrum, components or elevation CSV (path)")
    slave.parameter("hs_swell", 0.0, "swell Hs [m]; 0: no swell", nonnegative=True)
    slave.parameter("tp_swell", 16.0, "swell Tp [s]", positive=True)
    slave.parameter("gamma_swell", 3.3, "swell peak enhancement factor [-]", positive=True)
    slave.parameter("wave_heading", 180.0, "wave direction [deg] (capytaine's)")


def sea_scenario(slave, system="one_body", **extra):
    """A slave's wave parameters as the Scenario the monolithic run reads."""
    swell = slave.hs_swell > 0
    return Scenario(
        system,
        sea=slave.sea,
        hs=slave.hs,
        tp=slave.tp,
        gamma=slave.gamma,
        seed=int(slave.seed),
        n_components=int(slave.n_components),
        omega_min=None if slave.band_from_spectrum else slave.omega_min,
        omega_max=None if slave.band_from_spectrum else slave.omega_max,
        wave_file=slave.wave_file or None,
        hs_swell=slave.hs_swell if swell else None,
        tp_swell=slave.tp_swell if swell else None,
        gamma_swell=slave.gamma_swell,
        wave_heading=slave.wave_heading,
        **extra,
    )


def format_layout(rows):
    """Rows of a layout as a parameter's text, ``name,x,y,...;...``."""
    return ";".join(",".join(str(v) for v in r) for r in rows)


def parse_layout(text, fields, what):
    """``name,x,y,...;...`` -> rows; ValueError naming the entry otherwise."""
    rows = []
    for i, entry in enumerate([e for e in text.replace("\n", ";").split(";") if e.strip()], 1):
        parts = [p.strip() for p in entry.split(",")]
        try:
            if len(parts) != fields:
                raise ValueError
            rows.append((parts[0], *(float(p) for p in parts[1:])))
        except ValueError:
            raise ValueError(
                f"{what} entry {i} {entry.strip()!r}: expected {fields} fields"
            ) from None
    return rows


#: a carrier's motion in heave, roll and pitch as a force law's inputs (``<name>_carrier``)
CARRIER = tuple(state_names(DOF_SETS["heave_roll_pitch"]))
#: and in the DOFs six DOFs add (surge, sway and yaw), registered after them
CARRIER_SIX = tuple(state_names(added_dofs()[2]))
_CARRIER_UNITS = dict(zip(state_names(SIX), motion_units(SIX), strict=True))
#: the carrier's inputs in the models' six-DOF order (rigid.SIX): positions, then rates
CARRIER_STATE = tuple(f"{n}_carrier" for n in state_names(SIX))
#: the generalised force's names in the models' six-DOF order (``F_heave`` ... ``M_yaw``)
GENERALISED = tuple(force_names(SIX))
#: the gap indicator of a contact a unit does not have [m]: never crosses
UNUSED_GAP = 1e3


class CarrierSlave(UnitSlave):
    """A force law at a point of a carrier (a leg's LMU, a fender): inputs the carrier's
    motion (heave, roll and pitch, then surge, sway and yaw), outputs the generalised force
    on it and the contacts' gap indicators, all from one evaluation (:meth:`evaluate`) per
    set of inputs."""

    #: every carrier input: what each output may depend on
    INPUTS = CARRIER_STATE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._memo = None  # the outputs at the current inputs, until an input changes
        self._evaluated_outputs = set()  # the outputs :meth:`evaluate` gives
        self._fast = None

    def carrier_inputs(self, names):
        for name in names:
            self.input(f"{name}_carrier", 0.0, f"carrier {name} [{_CARRIER_UNITS[name]}]")

    def carrier_six_inputs(self):
        """The carrier's surge, sway and yaw and their rates (0 outside six DOFs)."""
        self.carrier_inputs(CARRIER_SIX)

    def generalised_outputs(self, dofs):
        """The law's generalised force on the carrier in ``dofs`` (``F_heave`` ...)."""
        for d in dofs:
            v = DOF_VARIABLES[d]
            text = f"its {v.force_meaning} on the carrier [{v.force_unit}]"
            self.output(v.force, text, self._value(v.force), self.INPUTS)

    def _value(self, name):
        self._evaluated_outputs.add(name)
        return lambda: self._evaluated()[name]

    def get_real(self, vrs):
        # the outputs of one evaluation, read together (the master reads every output it
        # needs of a unit in one call)
        fast = self._fast
        if fast is None:
            fast = self._fast = {
                v.value_reference: v.name
                for v in self.vars.values()
                if v.name in self._evaluated_outputs
            }
        if self.unit is not None and all(vr in fast for vr in vrs):
            values = self._evaluated()
            return [values[fast[vr]] for vr in vrs]
        return super().get_real(vrs)

    def _evaluated(self) -> dict:
        memo = self._memo
        if memo is None:
            attrs = self.__dict__
            memo = self._memo = self.evaluate(tuple(attrs[n] for n in CARRIER_STATE))
        return memo

    # every way an input changes forgets the outputs
    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._memo = None

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self._memo = None

    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        self._memo = None

    def evaluate(self, key) -> dict:  # pragma: no cover - abstract
        """Every output's value at the carrier's motion ``key`` (:data:`CARRIER_STATE`)."""
        raise NotImplementedError
