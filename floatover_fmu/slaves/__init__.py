"""pythonfmu slaves: one Fmi2Slave per file, thin adapters over ``floatover_fmu.models``.

Every script has a unique module name (``floatover_barge``, ``floatover_deck``, ...):
pythonfmu units in one process share the interpreter, and two scripts of the same
name collide.
"""
