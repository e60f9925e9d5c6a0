"""The one engine of every trial: a pilot flies a vehicle through a world under a filter.

``trial`` (:func:`run_trial`, :class:`Flight`, :class:`Trial`: the Python stepper and
the entry point), ``loop`` (the same trial in compiled code, dispatching the pilot,
the filter and the vehicle by code), ``columns`` (the one table of the log's columns)
and ``output`` (a trial's files: ``log.parquet``, ``metrics.json``,
``trajectory.png``). It sits above the simulated world (:mod:`vsrc.sim`), the filters
(:mod:`vsrc.core`, :mod:`vsrc.baselines`) and the pilots (:mod:`vsrc.pilots`), and
below everything that runs trials (the study, the app, the adapters).
"""

from vsrc.engine.columns import LOG_COLUMNS, LOG_TABLE
from vsrc.engine.trial import MAX_TIME, Flight, Trial, run_trial

__all__ = ["LOG_COLUMNS", "LOG_TABLE", "MAX_TIME", "Flight", "Trial", "run_trial"]
