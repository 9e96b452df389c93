"""Lazy access to the compiled extension ``cohydra._core``.

The pure-Python modules import the extension only when they need it, so that
``import cohydra`` (and ``cohydra.errors``, which the extension itself imports)
never runs into a circular import, and so that a missing build gives one clear
message instead of an obscure traceback.
"""

from __future__ import annotations

from types import ModuleType

__all__ = ["core"]


def core() -> ModuleType:
    """Return the compiled extension module ``cohydra._core``.

    Raises
    ------
    ImportError
        If the extension has not been built or installed.
    """
    try:
        from . import _core  # type: ignore[attr-defined]
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(
            "the compiled extension cohydra._core is not available; "
            "install the package with `pip install .` from the repository root"
        ) from exc
    return _core
