"""Exceptions raised by floatover.

Every error the package raises on bad input derives from :class:`FloatoverError`
and from the builtin it refines, so ``except ValueError`` keeps working for
callers that do not know the package.
"""


class FloatoverError(Exception):
    """Base class of every error floatover raises on purpose."""


class ProblemsError(FloatoverError, ValueError):
    """A file has problems; ``problems`` lists every one of them (one line for one, a count
    and an indented line each for several)."""

    def __init__(self, path, problems):
        self.path, self.problems = str(path), list(problems)
        if len(self.problems) == 1:
            super().__init__(f"{self.path}: {self.problems[0]}")
        else:
            head = f"{self.path}: {len(self.problems)} problems"
            super().__init__(head + "".join(f"\n  {p}" for p in self.problems))


class DatabaseError(FloatoverError, ValueError):
    """A hydrodynamic database is missing, malformed or inconsistent."""


class IdentificationError(FloatoverError, ValueError):
    """The impulse response or the radiation state-space model cannot be built."""
