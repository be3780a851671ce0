"""Defaults of the master that the command line shows before it imports the master."""

DEFAULT_TOLERANCE = 1e-3  # coupling error per step, relative to each signal's scale
