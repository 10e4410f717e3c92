"""The report's protocol over rows x seeds (``sb3-hopper reproduce``), its table and figure (the ``experiments`` extra).

``from sb3_hopper.experiments.reproduce import Protocol, reproduce`` runs it from Python.
"""

from sb3_hopper.experiments.reproduce import EXTRA_ROWS, QUICK, REPORT_ROWS, ROWS, Protocol

__all__ = ["EXTRA_ROWS", "QUICK", "REPORT_ROWS", "ROWS", "Protocol"]
