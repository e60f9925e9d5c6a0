"""Moved to :mod:`vsrc.analysis.paper` (the old path works until vsrc 0.3, warning)."""

from vsrc._moved import forward

__getattr__ = forward(__name__)
