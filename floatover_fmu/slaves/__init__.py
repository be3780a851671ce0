"""pythonfmu slaves: one Fmi2Slave per file, declarations of ports and parameters over
``floatover_fmu.models``.

pythonfmu units in one process share the interpreter, so two slave modules or packages of
the same name collide: the FMU builder (:mod:`floatover_fmu.build`) gives each FMU's slave
module and its copy of this package names unique to the FMU and its source.
"""
