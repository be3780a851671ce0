"""The one module that calls FMI: an FMU co-simulation unit reached through fmpy.

FMI status codes become values or errors here and nowhere else: ``fmi2Discard``
from ``fmi2DoStep`` is an expected outcome (:attr:`StepResult.DISCARDED`, the
master rejects the step); Error and Fatal become :class:`UnitError` carrying the
instance name, the time, the step size and the unit's last log messages.
"""

from __future__ import annotations

import enum
import shutil
import tempfile
from ctypes import byref

from floatover_fmu.errors import FloatoverError


class UnitError(FloatoverError, RuntimeError):
    """A unit reported Error or Fatal (or raised): which unit, when, in which call."""

    def __init__(self, name, function, time, step, detail):
        self.unit, self.function, self.time, self.step = name, function, time, step
        where = f"unit {name!r}: {function} failed at t = {time:.6g} s"
        if step is not None:
            where += f" (step {step:.6g} s)"
        super().__init__(f"{where}: {detail}")


class RealPort:
    """A fixed list of Real variables of one instance, read or written in one raw
    ``fmi2GetReal``/``fmi2SetReal`` call (fmpy's checked wrappers cost several
    microseconds a call; the co-simulation's hot loop makes hundreds of thousands)."""

    def __init__(self, slave, vrs):
        from ctypes import c_double, c_uint

        self.slave, self.n = slave, len(vrs)
        self.vrs = (c_uint * self.n)(*vrs)
        self.buffer = (c_double * self.n)()
        self._array = c_double * self.n
        self._get = slave.fmu._functions["fmi2GetReal"]
        self._set = slave.fmu._functions["fmi2SetReal"]

    def get(self):
        status = self._get(self.slave.fmu.component, self.vrs, self.n, self.buffer)
        if status > 1:
            self.slave.fail("fmi2GetReal", status)
        return self.buffer[:]

    def set(self, values):
        status = self._set(self.slave.fmu.component, self.vrs, self.n, self._array(*values))
        if status > 1:
            self.slave.fail("fmi2SetReal", status)


class StepResult(enum.Enum):
    OK = 0
    DISCARDED = 2


class Slave:
    """One FMI 2.0 co-simulation instance.

    ``Slave.fatal`` turns true, for the whole process, once any instance returns fmi2Fatal.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    name : str
        Instance name (used in every error message).
    parameters : dict, optional
        Start values by variable name, set before initialization.
    """

    fatal = False

    def __init__(self, path, name, parameters=None):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.name, self.path = name, str(path)
        self.messages = []
        self.description = read_model_description(self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self._tmp = tempfile.mkdtemp(prefix=f"floatover_{name}_")
        unzipped = extract(self.path, self._tmp)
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
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.time = 0.0
        self._call(
            "fmi2Instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        )
        self._parameters = dict(parameters or {})
        functions = self.fmu._functions
        self._do_step = functions["fmi2DoStep"]
        self._get_state = functions["fmi2GetFMUstate"]
        self._set_state = functions["fmi2SetFMUstate"]
        self._free_state = functions["fmi2FreeFMUstate"]
        self._alive = True

    def port(self, vrs) -> RealPort:
        return RealPort(self, list(vrs))

    def _detail(self, fallback):
        """The unit's Error/Fatal log messages on one line."""
        text = "; ".join(m for s, m in self.messages if s >= 3) or fallback
        return " ".join(text.split())

    def fail(self, function, status, step=None):
        if status >= 4:
            Slave.fatal = True
        raise UnitError(self.name, function, self.time, step, self._detail(f"status {status}"))

    def _log(self, env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.messages.append((int(status), text))
        del self.messages[:-20]

    def _call(self, function, call, step=None):
        from fmpy.fmi1 import FMICallException

        try:
            return call()
        except FMICallException as exc:
            if getattr(exc, "status", 0) >= 4:
                Slave.fatal = True
            raise UnitError(self.name, function, self.time, step, self._detail(str(exc))) from None
        except Exception as exc:  # noqa: BLE001 - anything else from the binary side
            raise UnitError(self.name, function, self.time, step, str(exc)) from None

    # -- variables -------------------------------------------------------------------------
    def vr(self, name):
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise UnitError(
                self.name,
                "lookup",
                self.time,
                None,
                f"no variable {name!r} (has {', '.join(self.variables)})",
            ) from None

    def set(self, values: dict):
        """Set Real and String variables by name (a wrong name is a UnitError)."""
        kinds = {k: self.variables[k].type if k in self.variables else self.vr(k) for k in values}
        reals = {k: v for k, v in values.items() if kinds[k] == "Real"}
        strings = {k: v for k, v in values.items() if kinds[k] == "String"}
        if reals:
            vrs, vals = [self.vr(k) for k in reals], [float(v) for v in reals.values()]
            self._call("fmi2SetReal", lambda: self.fmu.setReal(vrs, vals))
        if strings:
            vrs, vals = [self.vr(k) for k in strings], [str(v) for v in strings.values()]
            self._call("fmi2SetString", lambda: self.fmu.setString(vrs, vals))

    def set_real(self, vrs, values):
        self._call("fmi2SetReal", lambda: self.fmu.setReal(vrs, values))

    def get_real(self, vrs):
        return self._call("fmi2GetReal", lambda: self.fmu.getReal(vrs))

    def get(self, names):
        return dict(zip(names, self.get_real([self.vr(n) for n in names]), strict=True))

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
        status = self._do_step(self.fmu.component, time, step, 1)
        if status == 2:
            return StepResult.DISCARDED
        if status > 1:
            self.fail("fmi2DoStep", status, step)
        return StepResult.OK

    # -- state (raw calls: the master saves and restores at every step) --------------------
    def get_state(self):
        from fmpy.fmi2 import fmi2FMUstate

        state = fmi2FMUstate()
        status = self._get_state(self.fmu.component, byref(state))
        if status > 1:
            self.fail("fmi2GetFMUstate", status)
        return state

    def set_state(self, state):
        status = self._set_state(self.fmu.component, state)
        if status > 1:
            self.fail("fmi2SetFMUstate", status)

    def free_state(self, state):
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
        if self._alive:
            self._alive = False
            if Slave.fatal:
                shutil.rmtree(self._tmp, ignore_errors=True)
                return
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - closing after an error must not raise again
                pass
            try:
                self.fmu.freeInstance()
            except Exception:  # noqa: BLE001
                pass
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
