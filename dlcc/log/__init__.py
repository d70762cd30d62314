"""Run logs in MCAP: the only part of the package that reads or writes MCAP.

* :mod:`dlcc.log.writer` — :class:`~dlcc.log.writer.RunLog`, the log a study or a validation writes as it runs
  (Foxglove schemas, so the standard MCAP tooling and Foxglove Studio read it).
* :mod:`dlcc.log.reader` — :func:`~dlcc.log.reader.read_log` and the way back to the package's objects
  (problem, runs, coefficients, the whole study).
* :mod:`dlcc.log.replay` — listing, figures from the log alone, resimulation, overlays of two logs.
* :mod:`dlcc.log.export` — CSV and Parquet tables of every channel.
"""

#: How a load coefficient of −∞ is written in a log's JSON (which has no infinity): the string ``"-inf"``. A
#: ``null`` coefficient is +∞ (no limit: eq. 12's denominator ≤ 0, or τ_e = 0 in eq. 17, within the bound), and
#: −∞ is the same limit where the initially loaded run is already beyond the bound (:mod:`dlcc.coefficients`).
NEGATIVE_INFINITY_JSON = "-inf"
