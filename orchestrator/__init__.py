"""floatover orchestrator: runs the FMUs, couples them, and analyses the results."""

from floatover_fmu import __version__

__all__ = ["__version__"]
