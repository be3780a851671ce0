"""Exceptions raised by floatover.

Every error the package raises on bad input derives from :class:`FloatoverError`
and from the builtin it refines, so ``except ValueError`` keeps working for
callers that do not know the package.
"""


class FloatoverError(Exception):
    """Base class of every error floatover raises on purpose."""


class DatabaseError(FloatoverError, ValueError):
    """A hydrodynamic database is missing, malformed or inconsistent."""


class IdentificationError(FloatoverError, ValueError):
    """The impulse response or the radiation state-space model cannot be built."""
