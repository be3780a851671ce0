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


class ParameterError(FloatoverError, ValueError):
    """A parameter (a scenario column, a model's or an FMU's parameter) is out of its range;
    ``column`` names the scenario column it belongs to, or None. Callers read the column
    from this field, never from the message."""

    def __init__(self, message, column=None, *, detail=None):
        super().__init__(message)
        self.column = column
        #: the message without the leading ``column=``, for callers that name the column
        #: themselves (a CSV row's column, an FMU's parameter)
        self.detail = message if detail is None else detail

    @classmethod
    def of(cls, column, detail):
        """``column=detail``: a value of ``column`` and what is wrong with it."""
        return cls(f"{column}={detail}", column, detail=detail)


class DatabaseError(FloatoverError, ValueError):
    """A hydrodynamic database is missing, malformed or inconsistent."""


class IdentificationError(FloatoverError, ValueError):
    """The impulse response or the radiation state-space model cannot be built."""


class ExcitationError(FloatoverError, ValueError):
    """A wave excitation is malformed (the message names the value)."""
