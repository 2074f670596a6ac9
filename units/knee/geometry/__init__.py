"""Parametric knee geometry generated in code: the embedded natural knee and TKA knees.

``natural_knee()`` and ``tka_knee(patella="dome" | "anatomic")`` return a ``KneeModel``
(``units/knee/model.py``); every dimension is a named constant with its source in
``natural_dimensions.SOURCES`` / ``tka.SOURCES`` ("≈, unverified" marks values not checked
against the original paper).
"""
from .natural import natural_knee
from .natural_dimensions import SOURCES as NATURAL_SOURCES
from .tka import SOURCES as TKA_SOURCES
from .tka import tka_knee

__all__ = ["natural_knee", "tka_knee", "NATURAL_SOURCES", "TKA_SOURCES"]
