"""The one module that calls FMI: an FMU co-simulation unit reached through fmpy.

FMI status codes become values or errors here and nowhere else: ``fmi2Discard``
from ``fmi2DoStep`` is an expected outcome (:attr:`StepResult.DISCARDED`, the
master rejects the step); Error and Fatal become :class:`UnitError` carrying the
instance name, the time, the step size and the unit's last log messages.
"""

from __future__ import annotations

import enum
import functools
import hashlib
import os
import shutil
import tempfile
import weakref
from ctypes import byref
from pathlib import Path

from floatover_fmu.errors import FloatoverError


@functools.lru_cache(maxsize=64)
def _described(path, mtime_ns, size):
    from fmpy import read_model_description

    return read_model_description(path)


def model_description(path):
    """An FMU's model description (fmpy's), parsed once per file in a process: keyed by
    its path, modification time and size, so a rebuilt FMU is read anew. Shared: read it,
    never change it."""
    st = os.stat(path)
    return _described(str(path), st.st_mtime_ns, st.st_size)


class UnitError(FloatoverError, RuntimeError):
    """A unit reported Error or Fatal (or raised): which unit, when, in which call."""

    def __init__(self, name, function, time, step, detail):
        self.unit, self.function, self.time, self.step = name, function, time, step
        where = f"unit {name!r}: {function} failed at t = {time:.6g} s"
        if step is not None:
            where += f" (step {step:.6g} s)"
        super().__init__(f"{where}: {detail}")


_CALLS = {  # FMI type -> (get, set, ctypes element type)
    "Real": ("fmi2GetReal", "fmi2SetReal"),
    "Integer": ("fmi2GetInteger", "fmi2SetInteger"),
    "Enumeration": ("fmi2GetInteger", "fmi2SetInteger"),
    "Boolean": ("fmi2GetBoolean", "fmi2SetBoolean"),
    "String": ("fmi2GetString", "fmi2SetString"),
}


def hermite_inputs(path, variables) -> dict:
    """``{value input: derivative input}`` a unit declares it takes as cubic Hermites:
    ``<HermiteInputs><Input name="..." derivative="..."/>...</HermiteInputs>`` under
    ``VendorAnnotations/Tool name="floatover"`` of its model description (see
    ``fmus/README.md``). Pairs naming anything but two Real inputs are ignored: the master
    then treats the inputs as lines, which is always safe."""
    return _hermite_declarations(path, variables)[0]


def advanced_inputs(path, variables) -> set:
    """The Hermite inputs (values and derivatives) that the unit moves along their rate
    inputs ``d<name>`` over a step, so that its outputs after a step are those at the
    step's end with no input set: the pairs of a ``HermiteInputs`` element with
    ``advanced="true"`` whose rate inputs exist (Real inputs)."""
    return _hermite_declarations(path, variables)[1]


def _hermite_declarations(path, variables):
    """``(hermite_inputs, advanced_inputs)`` from one reading of the model description."""
    from xml.etree import ElementTree

    def real_input(n):
        return n in variables and variables[n].causality == "input" and variables[n].type == "Real"

    found, advanced = {}, set()
    # the annotations come before the variables (FMI 2.0's order): read up to them
    root = ElementTree.Element("fmiModelDescription")
    for event, element in ElementTree.iterparse(path, events=("start", "end")):
        if event == "start" and element.tag == "ModelVariables":
            break
        if event == "end" and element.tag == "VendorAnnotations":
            root.append(element)
    for tool in root.iterfind("VendorAnnotations/Tool"):
        if tool.get("name") != "floatover":
            continue
        for block in tool.iterfind("HermiteInputs"):
            for item in block.iterfind("Input"):
                pair = item.get("name"), item.get("derivative")
                if not all(real_input(n) for n in pair):
                    continue
                found[pair[0]] = pair[1]
                if block.get("advanced") == "true" and all(real_input("d" + n) for n in pair):
                    advanced.update(pair)
    return found, advanced


def _ctype(kind):
    from ctypes import c_char_p, c_double, c_int

    return {"Real": c_double, "String": c_char_p}.get(kind, c_int)


def _from_fmi(kind, value):
    if kind == "Real":
        return value
    if kind == "String":
        return (value or b"").decode("utf-8", "replace")
    return float(value) if kind in ("Integer", "Enumeration") else float(bool(value))


def _to_fmi(kind, value):
    if kind == "Real":
        return float(value)
    if kind == "String":
        return str(value).encode("utf-8")
    if kind == "Boolean":
        return 1 if value else 0
    return int(round(float(value)))


class DerivativePort:
    """Derivatives of a fixed list of Real inputs, each of its order, set in one raw
    ``fmi2SetRealInputDerivatives`` call: a unit that interpolates its inputs takes each
    input over the coming step as the Taylor polynomial of its value with those
    derivatives (FMI 2.0, 4.2.1). A reference appears once per order sent."""

    def __init__(self, slave, vrs, orders):
        from ctypes import c_double, c_int, c_uint

        self.slave, self.n = slave, len(vrs)
        self._vrs = (c_uint * self.n)(*vrs)
        self._orders = (c_int * self.n)(*orders)
        self._buffer = (c_double * self.n)()
        self._call = slave.fmu._functions["fmi2SetRealInputDerivatives"]

    def set(self, values):
        self._buffer[:] = values
        status = self._call(self.slave.fmu.component, self._vrs, self.n, self._orders, self._buffer)
        if status > 1:
            self.slave.fail("fmi2SetRealInputDerivatives", status)


class Port:
    """A fixed list of variables of one instance, read or written in one raw call per
    type (``fmi2GetReal``/``fmi2SetReal``, and the Integer, Boolean and String calls
    where the port has such variables). fmpy's checked wrappers cost several
    microseconds a call; the co-simulation's hot loop makes hundreds of thousands.

    ``keys`` are ``(type, valueReference)`` pairs (:meth:`Slave.key`): value references
    are unique only within a type. Values are floats (Integer and Boolean converted,
    ``True`` as 1.0) and ``str`` for String variables.
    """

    def __init__(self, slave, keys):
        from ctypes import c_uint

        self.slave, self.n = slave, len(keys)
        functions = slave.fmu._functions
        groups = {}
        for i, (kind, vr) in enumerate(keys):
            groups.setdefault(kind, ([], []))
            groups[kind][0].append(i)
            groups[kind][1].append(vr)
        self._groups = []
        for kind, (positions, vrs) in groups.items():
            get, set_ = _CALLS[kind]
            array = _ctype(kind) * len(vrs)
            self._groups.append(
                (
                    kind,
                    positions,
                    (c_uint * len(vrs))(*vrs),
                    len(vrs),
                    array,
                    array(),
                    functions[get],
                    functions[set_],
                    get,
                    set_,
                )
            )
        self._real = len(self._groups) == 1 and self._groups[0][0] == "Real"
        if self._real:  # the hot path: Real variables only, one call each way
            _, _, self._vrs, _, self._array, self._buffer, self._get, self._set = self._groups[0][
                :8
            ]
            self._in = self._array()

    def get(self):
        component = self.slave.fmu.component
        if self._real:
            status = self._get(component, self._vrs, self.n, self._buffer)
            if status > 1:
                self.slave.fail("fmi2GetReal", status)
            return self._buffer[:]
        out = [0.0] * self.n
        for kind, positions, vrs, n, _, buffer, call, _, name, _ in self._groups:
            status = call(component, vrs, n, buffer)
            if status > 1:
                self.slave.fail(name, status)
            for i, value in zip(positions, buffer, strict=True):
                out[i] = _from_fmi(kind, value)
        return out

    def set(self, values):
        component = self.slave.fmu.component
        if self._real:
            buffer = self._in
            buffer[:] = values  # the unit copies them in the call
            status = self._set(component, self._vrs, self.n, buffer)
            if status > 1:
                self.slave.fail("fmi2SetReal", status)
            return
        for kind, positions, vrs, n, array, _, _, call, _, name in self._groups:
            status = call(component, vrs, n, array(*(_to_fmi(kind, values[i]) for i in positions)))
            if status > 1:
                self.slave.fail(name, status)


class UnitTerminated(FloatoverError):
    """A unit ended its simulation (fmi2Discard from fmi2DoStep, then fmi2Terminated): the
    run ends there normally, at ``time`` [s], its last successful time."""

    def __init__(self, name, time):
        super().__init__(f"unit {name!r} ended its simulation at t = {time:g} s (fmi2Terminated)")
        self.name, self.time = name, float(time)


class StepResult(enum.Enum):
    OK = 0
    DISCARDED = 2


class Slave:
    """One FMI 2.0 co-simulation instance.

    ``Slave.fatal`` turns true, for the whole process, once any instance returns
    fmi2Fatal; from then on no FMI function is called on any instance (FMI 2.0,
    section 2.1.3), only the extracted files are removed.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    name : str
        Instance name (used in every error message).
    parameters : dict, optional
        Start values by variable name, set before initialization.

    Attributes
    ----------
    can_save_state : bool
        The FMU's ``canGetAndSetFMUstate``.
    variable_step : bool
        The FMU's ``canHandleVariableCommunicationStepSize``.
    sha256 : str
        Hash of the ``.fmu`` file loaded (for provenance).
    """

    fatal = False
    #: live instances by name, to file each log message under the instance it names
    _instances = weakref.WeakValueDictionary()
    #: the instance holding each FMU (by guid) that can be instantiated only once per process
    _once = weakref.WeakValueDictionary()

    def __init__(self, path, name, parameters=None):
        from fmpy import calloc, extract, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            fmi2FMUstate,
        )

        self.name, self.path = name, str(path)
        self.messages = []
        Slave._instances[name] = self
        self.time = 0.0
        self._alive = False
        self._tmp = None
        try:
            self.description = model_description(self.path)
        except Exception as exc:  # noqa: BLE001 - missing file, not a zip, bad XML
            detail = "no such file" if isinstance(exc, FileNotFoundError) else str(exc)
            raise UnitError(name, "load", 0.0, None, f"{self.path}: {detail}") from None
        cs = self.description.coSimulation
        if cs is None:
            raise UnitError(name, "load", 0.0, None, f"{self.path} is not a co-simulation FMU")
        if cs.canBeInstantiatedOnlyOncePerProcess:
            holder = Slave._once.get(self.description.guid)
            if holder is not None and holder._alive:
                raise UnitError(
                    name,
                    "load",
                    0.0,
                    None,
                    f"{self.path} can be instantiated only once per process "
                    f"(canBeInstantiatedOnlyOncePerProcess) and unit {holder.name!r} holds it; "
                    "run one instance per process, or another FMU",
                )
            Slave._once[self.description.guid] = self
        self.can_save_state = bool(cs.canGetAndSetFMUstate)
        self.variable_step = bool(cs.canHandleVariableCommunicationStepSize)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.sha256 = hashlib.sha256(Path(self.path).read_bytes()).hexdigest()
        self._tmp = tempfile.mkdtemp(prefix=f"floatover_{name}_")
        # the extracted files go with the instance, or at exit for one never closed
        weakref.finalize(self, shutil.rmtree, self._tmp, ignore_errors=True)
        try:
            unzipped = extract(self.path, self._tmp)
        except OSError as exc:  # a full disk or a file size limit: name the unit and where
            raise UnitError(
                name,
                "load",
                0.0,
                None,
                f"{self.path}: cannot be extracted to {self._tmp} ({exc.strerror or exc})",
            ) from None
        self.hermite, self.advanced = _hermite_declarations(
            Path(unzipped) / "modelDescription.xml", self.variables
        )
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(callbacks))
        except Exception:  # noqa: BLE001 - fmpy's optional proxy; messages still arrive raw
            pass
        self._callbacks = callbacks
        self.fmu = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=unzipped,
            modelIdentifier=cs.modelIdentifier,
            instanceName=name,
        )
        self._call(
            "fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        )
        self._alive = True
        # loggingOn at instantiation is a request only: some exporters (pythonfmu among them)
        # pass a unit's messages, its reasons for failing included, only once debug logging
        # is switched on for all categories
        self._call("fmi2SetDebugLogging", lambda: self.fmu.setDebugLogging(True, []))
        self._parameters = dict(parameters or {})
        functions = self.fmu._functions
        self._do_step = functions["fmi2DoStep"]
        self._get_state = functions["fmi2GetFMUstate"]
        self._state_type = fmi2FMUstate
        self._set_state = functions["fmi2SetFMUstate"]
        self._free_state = functions["fmi2FreeFMUstate"]

    def port(self, keys) -> Port:
        return Port(self, list(keys))

    @property
    def interpolates_inputs(self) -> bool:
        """Whether the unit takes its inputs' derivatives (``canInterpolateInputs``)."""
        return bool(self.description.coSimulation.canInterpolateInputs)

    def derivative_port(self, vrs, orders) -> DerivativePort:
        return DerivativePort(self, list(vrs), list(orders))

    def _detail(self, fallback):
        """The unit's Error/Fatal log messages on one line."""
        found = [m for s, m in self.messages if s >= 3]
        # pythonfmu adds a generic line after the unit's own reason: keep the reason
        own = [m for m in found if not m.startswith("Fatal py exception encountered")]
        text = "; ".join(own or found) or fallback
        return " ".join(text.split())

    def fail(self, function, status, step=None):
        if status >= 4:
            Slave.fatal = True
        raise UnitError(self.name, function, self.time, step, self._detail(f"status {status}"))

    def _log(self, env, instance, status, category, message):
        # a message is filed under the instance it names: an exporter may keep the logger of
        # the instance created last and send every instance's messages through it
        text = message.decode("utf-8", "replace") if message else ""
        name = instance.decode("utf-8", "replace") if instance else self.name
        target = Slave._instances.get(name)
        target = self if target is None else target
        target.messages.append((int(status), text))
        del target.messages[:-20]

    def _usable(self, function, step=None):
        """A UnitError instead of a call that FMI forbids after an fmi2Fatal."""
        if Slave.fatal:
            raise UnitError(
                self.name, function, self.time, step, "not called: a unit returned fmi2Fatal"
            )

    def _call(self, function, call, step=None):
        from fmpy.fmi1 import FMICallException

        self._usable(function, step)
        try:
            return call()
        except FMICallException as exc:
            if getattr(exc, "status", 0) >= 4:
                Slave.fatal = True
            raise UnitError(self.name, function, self.time, step, self._detail(str(exc))) from None
        except Exception as exc:  # noqa: BLE001 - anything else from the binary side
            raise UnitError(self.name, function, self.time, step, str(exc)) from None

    # -- variables -------------------------------------------------------------------------
    def _variable(self, name):
        try:
            return self.variables[name]
        except KeyError:
            raise UnitError(
                self.name,
                "lookup",
                self.time,
                None,
                f"no variable {name!r} (has {', '.join(self.variables)})",
            ) from None

    def vr(self, name) -> int:
        """The value reference of a variable (unique only within its type: see :meth:`key`)."""
        return self._variable(name).valueReference

    def key(self, name) -> tuple:
        """``(type, valueReference)`` of a variable: what identifies it in this FMU."""
        v = self._variable(name)
        return v.type, v.valueReference

    def set(self, values: dict):
        """Set variables of any type by name (a wrong name is a UnitError; a value that
        does not fit the type names the variable)."""
        if not values:
            return
        keys = [self.key(k) for k in values]
        values = {
            name: self._item(name, kind, v)
            for (kind, _), (name, v) in zip(keys, values.items(), strict=True)
        }
        for (kind, _), (name, value) in zip(keys, values.items(), strict=True):
            try:
                _to_fmi(kind, value)
            except (TypeError, ValueError):
                raise UnitError(
                    self.name, "set", self.time, None, f"{name}={value!r} is not a {kind} value"
                ) from None
        port = self.port(keys)
        self._usable("set")
        port.set(list(values.values()))

    def _item(self, name, kind, value):
        """An Enumeration value given by its item's name, as the item's value; UnitError
        listing the items for a name the type does not have."""
        if kind != "Enumeration" or not isinstance(value, str):
            return value
        declared = getattr(self.variables[name], "declaredType", None)
        items = {i.name: int(i.value) for i in getattr(declared, "items", None) or []}
        if value not in items:
            raise UnitError(
                self.name,
                "set",
                self.time,
                None,
                f"{name}={value!r} is not an item of its Enumeration (items: "
                f"{', '.join(f'{k} = {v}' for k, v in items.items()) or 'none declared'})",
            )
        return items[value]

    def get(self, names) -> dict:
        """Values of variables of any type by name (floats; str for String)."""
        port = self.port([self.key(n) for n in names])
        self._usable("get")
        return dict(zip(names, port.get(), strict=True))

    def set_real(self, vrs, values):
        self._call("fmi2SetReal", lambda: self.fmu.setReal(vrs, values))

    def get_real(self, vrs):
        return self._call("fmi2GetReal", lambda: self.fmu.getReal(vrs))

    # -- life cycle ------------------------------------------------------------------------
    def initialize(self, start_time=0.0, stop_time=None):
        self.time = float(start_time)
        self._call(
            "fmi2SetupExperiment",
            lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time),
        )
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        if self._parameters:
            self.set(self._parameters)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, time, step) -> StepResult:
        self.time = time
        if Slave.fatal:
            self._usable("fmi2DoStep", step)
        status = self._do_step(self.fmu.component, time, step, 1)
        if status == 2:
            ended = self._terminated()
            if ended is not None:
                raise UnitTerminated(self.name, ended)
            return StepResult.DISCARDED
        if status > 1:
            self.fail("fmi2DoStep", status, step)
        return StepResult.OK

    def _terminated(self):
        """After a discarded step: the last successful time if the unit says it terminated
        (fmi2GetBooleanStatus(fmi2Terminated)), else None (a unit that cannot tell has not)."""
        from fmpy.fmi2 import fmi2Terminated

        try:
            if not self.fmu.getBooleanStatus(fmi2Terminated):
                return None
        except Exception:  # noqa: BLE001 - the status is optional in FMI 2.0
            return None
        try:
            from fmpy.fmi2 import fmi2LastSuccessfulTime

            return float(self.fmu.getRealStatus(fmi2LastSuccessfulTime))
        except Exception:  # noqa: BLE001
            return self.time

    # -- state (raw calls: the master saves and restores at every step) --------------------
    def get_state(self):
        if Slave.fatal:
            self._usable("fmi2GetFMUstate")
        state = self._state_type()
        status = self._get_state(self.fmu.component, byref(state))
        if status > 1:
            self.fail("fmi2GetFMUstate", status)
        return state

    def set_state(self, state):
        if Slave.fatal:
            self._usable("fmi2SetFMUstate")
        status = self._set_state(self.fmu.component, state)
        if status > 1:
            self.fail("fmi2SetFMUstate", status)

    def free_state(self, state):
        """Free a saved state; nothing after an fmi2Fatal (the memory goes with the process)."""
        if Slave.fatal:
            return
        status = self._free_state(self.fmu.component, byref(state))
        if status > 1:
            self.fail("fmi2FreeFMUstate", status)

    def serialize_state(self, state) -> bytes:
        return bytes(self._call("fmi2SerializeFMUstate", lambda: self.fmu.serializeFMUstate(state)))

    def deserialize_state(self, data: bytes):
        return self._call(
            "fmi2DeSerializeFMUstate", lambda: self.fmu.deSerializeFMUstate(bytes(data))
        )

    def close(self):
        """Terminate and free the instance; after an fmi2Fatal from any instance the FMI
        standard allows no further call on any of them, so then only the files go."""
        if self._alive and not Slave.fatal:
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - closing after an error must not raise again
                pass
            try:
                self.fmu.freeInstance()
            except Exception:  # noqa: BLE001
                pass
        self._alive = False
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
