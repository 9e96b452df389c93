"""``python -m cohydra.reproduce --out docs``: write the reproduction report (see :mod:`cohydra.report`)."""

from __future__ import annotations

import sys

from .report.driver import main, reproduce

__all__ = ["reproduce"]

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
