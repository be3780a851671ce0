"""floatover_fmu: the physics of floatover and the FMUs that carry it."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("floatover")
except PackageNotFoundError:  # a source tree that is not installed, or a copy in an FMU
    __version__ = "0.0.0+unknown"
