"""Run logs in MCAP: the only part of the package that reads or writes MCAP.

* :mod:`dlcc.log.writer` — :class:`~dlcc.log.writer.RunLog`, the log a study or a validation writes as it runs
  (Foxglove schemas, so the standard MCAP tooling and Foxglove Studio read it).
* :mod:`dlcc.log.reader` — :func:`~dlcc.log.reader.read_log` and the way back to the package's objects
  (problem, runs, coefficients, the whole study).
* :mod:`dlcc.log.replay` — listing, figures from the log alone, resimulation, overlays of two logs.
* :mod:`dlcc.log.export` — CSV and Parquet tables of every channel.
"""
