"""floatover orchestrator: runs the FMUs, couples them, and analyses the results."""

__all__ = ["__version__"]


def __getattr__(name):
    if name == "__version__":
        import floatover_fmu

        return floatover_fmu.__version__
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
