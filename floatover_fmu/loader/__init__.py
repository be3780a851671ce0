"""The FMU loader: C source compiled by the FMU builder (not imported)."""
