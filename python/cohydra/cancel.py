"""Stopping a run or a study from outside: :class:`CancelToken`.

A token given to :func:`cohydra.run` (``cancel=token``) or :func:`cohydra.montecarlo` stops the work when
it is cancelled — by :meth:`CancelToken.cancel` from any thread, by Ctrl-C during the work, or by a trigger
set in advance, which makes interruption deterministic (no wall clock):

* ``CancelToken(after_samples=N)``: a study stops once N samples have finished (the samples in flight
  are interrupted and dropped; the finished rows are kept);
* ``CancelToken(at_time=t)``: a run stops at its first progress report at or after simulated time ``t``
  (s; about a hundred reports per run), raising :class:`cohydra.errors.Interrupted`.

A cancelled run raises :class:`~cohydra.errors.Interrupted` (a :class:`~cohydra.SimulationError`); Ctrl-C
raises ``KeyboardInterrupt`` as usual and cancels the token given.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, overload

from . import _native

if TYPE_CHECKING:
    from . import _core

__all__ = ["CancelToken"]


class CancelToken:
    """A cancellation token (see the module docstring); thread-safe, reusable only until cancelled.

    Parameters
    ----------
    after_samples:
        Cancel once a study has finished this many samples.
    at_time:
        Cancel once a run reaches this simulated time (s).
    """

    def __init__(self, after_samples: int | None = None, at_time: float | None = None) -> None:
        self._inner: _core.CancelToken = _native.ext.CancelToken(after_samples, at_time)

    def cancel(self) -> None:
        """Cancel now: the run or study stops at its next check."""
        self._inner.cancel()

    @property
    def cancelled(self) -> bool:
        """Whether the token was cancelled (by :meth:`cancel`, Ctrl-C or a trigger)."""
        return bool(self._inner.cancelled)

    @property
    def after_samples(self) -> int | None:
        """The sample trigger, or None."""
        return self._inner.after_samples

    @property
    def at_time(self) -> float | None:
        """The time trigger (s), or None."""
        return self._inner.at_time

    def __repr__(self) -> str:
        return f"CancelToken(cancelled={self.cancelled}, after_samples={self.after_samples}, at_time={self.at_time})"


@overload
def inner(token: None) -> None: ...
@overload
def inner(token: CancelToken) -> _core.CancelToken: ...
def inner(token: CancelToken | None) -> _core.CancelToken | None:
    """The core token of ``token`` (None passes through); anything else is a ConfigError naming ``cancel``."""
    if token is None:
        return None
    if not isinstance(token, CancelToken):
        from .errors import ConfigError

        raise ConfigError(f"must be a cohydra.CancelToken, got {type(token).__name__}", field="cancel")
    return token._inner
