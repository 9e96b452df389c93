"""Lazy access to the compiled extension ``cohydra._core``.

The pure-Python modules import the extension only when they need it, so that
``import cohydra`` (and ``cohydra.errors``, which the extension itself imports)
never runs into a circular import, and so that a missing build gives one clear
message instead of an obscure traceback.

``_native.ext`` is the same module, typed by its stub ``_core.pyi`` (the package's calls into the
core are checked against it); it is imported on first use like :func:`core`.
"""

from __future__ import annotations

import functools
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Mapping

    import numpy as np
    from numpy.typing import ArrayLike, NDArray

    from . import _core as ext

__all__ = ["core", "ext", "lugre_stribeck", "pure"]


def core() -> ModuleType:
    """Return the compiled extension module ``cohydra._core``.

    Raises
    ------
    ImportError
        If the extension has not been built or installed.
    """
    try:
        from . import _core
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(
            "the compiled extension cohydra._core is not available; "
            "install the package with `pip install .` from the repository root"
        ) from exc
    return _core


if not TYPE_CHECKING:

    def __getattr__(name: str) -> Any:
        """``ext``: the extension module (:func:`core`), imported on first use."""
        if name == "ext":
            return core()
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@functools.lru_cache(maxsize=512)
def pure(name: str, *args: str | float) -> Any:
    """``core().name(*args)`` for a pure function of text and numbers, computed once per argument tuple.

    Validating the same configuration text or evaluating the segments of the same reference again
    (a scenario, its nominal plant, an override, the metrics and the summary of one run) then does
    not cross into the core again. Errors are not cached. Lists in the result come back as tuples,
    so that no caller can change the cached value.
    """
    out = getattr(core(), name)(*args)
    return tuple(tuple(v) if isinstance(v, list) else v for v in out) if isinstance(out, list) else out


def lugre_stribeck(friction: Mapping[str, Any], v: ArrayLike) -> NDArray[np.float64]:
    """s(ẋ) = F_sl + (F_st − F_sl) exp(−(ẋ/ẋ_s)²) (N) (2.33a) of a LuGre friction table at the speeds
    ``v`` (any shape), by the core's ``LuGre::stribeck`` in one call."""
    import numpy as np

    arr = np.asarray(v, dtype=np.float64)
    table = {k: friction[k] for k in ("sigma0", "sigma1", "sigma2", "f_st", "f_sl", "v_s") if k in friction}
    out: NDArray[np.float64] = np.asarray(core().lugre_stribeck(table, np.ascontiguousarray(arr).ravel()))
    return out.reshape(arr.shape)
