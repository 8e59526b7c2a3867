"""Error types of the plant model library; each subclasses a built-in, so either catches it."""

from __future__ import annotations

import reprlib

# repr() of a value in a message, bounded: in a YAML document of a few hundred bytes, lists of
# aliases of lists of aliases nest to a value whose full repr has billions of elements
_REPR = reprlib.Repr()
_REPR.maxlevel = 2
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 10
_REPR.maxstring = _REPR.maxother = 200


def bounded_repr(value: object) -> str:
    """repr(value), with long strings and deep or long containers shortened by '...'."""
    return _REPR.repr(value)


def shortened(text: str, limit: int = 400) -> str:
    """text, cut to its first `limit` characters and '...' where longer."""
    return text if len(text) <= limit else text[:limit] + "..."


class ModelError(Exception):
    """Base class of every error the model library raises."""


class ParameterError(ModelError, ValueError):
    """A model parameter is missing, unknown, not finite or outside its allowed range."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"parameter {name} = {value!r} is invalid: allowed {allowed}")


class InputError(ModelError, ValueError):
    """A step input (valve command, demand) is NaN, infinite or has the wrong shape."""


class ScenarioError(ModelError, ValueError):
    """A scenario file is malformed; the message names the field, the value and what is allowed."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(
            f"scenario field {field} = {bounded_repr(value)} is invalid: allowed {allowed}"
        )


class IntegrationError(ModelError, RuntimeError):
    """The integrator produced a non-finite state or an external solver failed (message kept)."""


class StateError(ModelError, RuntimeError):
    """A Plant method was called in a state that does not allow it (e.g. observe() while the
    period's valve command is still owed after advance_ahead())."""
