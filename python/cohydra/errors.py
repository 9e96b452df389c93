"""Exception hierarchy of cohydra.

Every error raised on purpose by cohydra, in Python or in the Rust core, is a
:class:`CohydraError`. The concrete classes also derive from the matching
built-in exception, so that generic handlers (``except ValueError``) keep
working:

* :class:`ConfigError` (``ValueError``): a configuration value is missing,
  malformed or physically meaningless; ``.field`` names it with a dotted path
  such as ``robots[1].link_masses[2]``.
* :class:`StateError` (``ValueError``): a state or input array has the wrong
  shape or holds a non-finite value.
* :class:`SimulationError` (``RuntimeError``): a simulation could not continue
  (also an internal error of the core, reported as "internal error (panic): …").
* :class:`Interrupted` (a :class:`SimulationError`): a run was stopped through its
  :class:`cohydra.CancelToken` (``cancel()``, or a trigger set in advance).

The Rust bindings import this module and raise these classes as
``ConfigError(message, field)`` and ``StateError(message)`` /
``SimulationError(message)``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CohydraError", "ConfigError", "StateError", "SimulationError", "Interrupted"]


class CohydraError(Exception):
    """Base class of every error that cohydra raises on purpose."""


class ConfigError(CohydraError, ValueError):
    """An invalid configuration value (or simulation argument).

    Parameters
    ----------
    message:
        What is wrong.
    field:
        Dotted path of the offending field, e.g. ``object.mass`` or
        ``robots[0].link_lengths[1]``; ``None`` if no single field is to blame.
        The rendered message always contains the field.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        self.message: str = str(message)
        self.field: str | None = None if field is None else str(field)
        text = self.message
        if self.field and self.field not in text:
            text = f"invalid configuration field `{self.field}`: {text}"
        super().__init__(text)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle support: rebuild from the message and the field."""
        return (type(self), (self.message, self.field))


class StateError(CohydraError, ValueError):
    """A state, input or pose array has the wrong shape or a non-finite entry."""


class SimulationError(CohydraError, RuntimeError):
    """A simulation could not continue (integrator failure, unreachable pose...)."""


class Interrupted(SimulationError):
    """A run stopped through its :class:`cohydra.CancelToken` (``cancel()`` or a trigger); nothing is
    wrong with the model. The message gives the simulated time reached."""
