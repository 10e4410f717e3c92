"""The report's protocol over rows x seeds (``sb3-hopper reproduce``), its table and figure (the ``experiments`` extra).

``from sb3_hopper.experiments.reproduce import Protocol, reproduce`` runs it from Python; the rows are records of
:mod:`sb3_hopper.registry`.
"""

from sb3_hopper.experiments.protocol import EXTRA_ROWS, QUICK, ROWS, Protocol

__all__ = ["EXTRA_ROWS", "QUICK", "ROWS", "Protocol"]
