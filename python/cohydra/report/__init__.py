"""The reproduction report (``docs/reproduction.md``): every thesis scenario run and compared with the thesis.

Modules, dependencies one way: :mod:`.model` (the agreement rule and the row structure),
:mod:`.format` (numbers and Markdown), :mod:`.analysis` (the quantities the sections share),
:mod:`.figures` and :mod:`.context` ← the chapter sections (:mod:`.ch3`, :mod:`.ch45`, :mod:`.ch67`,
:mod:`.ch8`) and the studies that settle each disagreement (``settle_*``) ← :mod:`.driver` (assembly,
:func:`reproduce` and the command line).
"""

from .driver import SCENARIOS, reproduce

__all__ = ["SCENARIOS", "reproduce"]
