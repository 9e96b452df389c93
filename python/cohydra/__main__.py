"""``python -m cohydra``: the command-line interface (see :mod:`cohydra.cli`)."""

from .cli import main

raise SystemExit(main())
