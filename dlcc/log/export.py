"""Run logs as tables: one CSV or Parquet file per channel, nested fields flattened to columns."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from dlcc.errors import DlccError
from dlcc.log import NEGATIVE_INFINITY_JSON
from dlcc.log.reader import ChannelData, LogContents


def _flatten(prefix: str, value, row: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, row)
    elif isinstance(value, list):
        if value and isinstance(value[0], dict):  # scene primitives: not tabular
            row[prefix] = json.dumps(value)
        else:
            for i, v in enumerate(value):
                _flatten(f"{prefix}[{i}]", v, row)
    else:
        row[prefix] = float(value) if value == NEGATIVE_INFINITY_JSON else value


def scene_channels(log: LogContents) -> list[str]:
    """Topics of the ``foxglove.SceneUpdate`` channels: 3-D line strips for Foxglove, which :func:`export_csv` skips."""
    return [t for t, ch in log.channels.items() if ch.schema_name == "foxglove.SceneUpdate"]


def channel_table(ch: ChannelData) -> tuple[list[str], list[dict]]:
    """One channel as a table: the column names (``log_time_s``, then the flattened message fields) and its rows.

    Nested objects become dotted names (``deviation_m.x``), arrays indexed ones (``theta_rad[0]``); ``null``
    (an unbounded load coefficient, +∞) is ``None``, and a coefficient of −∞ (``"-inf"``) the float −∞.
    """
    rows = []
    for t, m in zip(ch.log_time_ns, ch.messages, strict=True):
        row = {"log_time_s": t / 1e9}
        _flatten("", m, row)
        rows.append(row)
    return (list(rows[0]) if rows else ["log_time_s"]), rows


def _exported_channels(log: LogContents, out_dir: Path, suffix: str):
    """(topic, channel, file path) of every channel written as a table (all but :func:`scene_channels`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    skip = set(scene_channels(log))
    for topic, ch in log.channels.items():
        if topic not in skip:
            yield topic, ch, out_dir / (topic.strip("/").replace("/", "__") + suffix)


def export_csv(log: LogContents, out_dir: Path) -> list[Path]:
    """One CSV per channel (:func:`channel_table`).

    The ``foxglove.SceneUpdate`` channels (:func:`scene_channels`) are not tables and are skipped:
    the link shapes they draw are the ``flexural`` channel's coordinates, which are exported.
    """
    files = []
    for _, ch, path in _exported_channels(log, out_dir, ".csv"):
        columns, rows = channel_table(ch)
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns)
            w.writeheader()
            w.writerows(rows)
        files.append(path)
    return files


def export_parquet(log: LogContents, out_dir: Path) -> list[Path]:
    """One Parquet file per channel, the same tables as :func:`export_csv` with typed columns.

    For pandas (``pd.read_parquet``) and polars (``pl.read_parquet``); needs ``pyarrow``
    (``pip install 'dlcc[parquet]'``). Numbers are float64 (``null`` → missing), the log time too.
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise DlccError("Parquet export needs pyarrow: pip install 'dlcc[parquet]' (or pip install pyarrow)") from None
    files = []
    for topic, ch, path in _exported_channels(log, out_dir, ".parquet"):
        columns, rows = channel_table(ch)
        arrays = {c: [r.get(c) for r in rows] for c in columns}
        table = pa.table({c: pa.array(v, type=_arrow_type(pa, v)) for c, v in arrays.items()},
                         metadata={"topic": topic, "schema": ch.schema_name, "source_log": str(log.path)})
        pq.write_table(table, path)
        files.append(path)
    return files


def _arrow_type(pa, values: list):
    """float64 for numbers (ints too, so that a column never changes type between logs), else inferred."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return None
