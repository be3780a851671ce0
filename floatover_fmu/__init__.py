"""floatover_fmu: the physics of floatover and the FMUs that carry it."""


def __getattr__(name):
    # the version is looked up on first use: importlib.metadata costs a start-up otherwise
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("floatover")
        except PackageNotFoundError:  # a source tree not installed, or a copy in an FMU
            return "0.0.0+unknown"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
