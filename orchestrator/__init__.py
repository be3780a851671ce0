"""floatover orchestrator: runs the FMUs, couples them, and analyses the results."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("floatover")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
