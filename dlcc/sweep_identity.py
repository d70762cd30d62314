"""What a sweep table was computed for, so that ``resume`` keeps only rows of the same sweep.

A sweep's rows are keyed by the values of its varied fields alone, so a table resumed under another case file, another
controller or without the exact search would mix its old rows with the new ones. Beside ``sweep.csv`` the sweep
writes ``sweep.csv.json``: the case it varied (parsed, defaults filled; its ``name`` and ``description`` left out,
as they change no result, and so are the varied fields, which every design sets) and whether the exact search ran.
:func:`check_resume` refuses a table whose record differs, naming the first fields that do.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from dlcc.errors import CaseFileError
from dlcc.files import write_text_atomic

#: How many differing fields the refusal names, and how long a value it shows.
_SHOWN_DIFFERENCES = 3
_SHOWN_CHARACTERS = 60


def identity_path(table: Path) -> Path:
    """The record beside the table ``table`` (``sweep.csv`` → ``sweep.csv.json``: no other file's name)."""
    return table.with_name(table.name + ".json")


def case_record(data: dict) -> dict[str, Any]:
    """What of a case (as read from TOML) its results depend on: the parsed case, defaults filled, as JSON values,
    without its ``name`` and ``description``.

    Raises
    ------
    CaseFileError
        If the case does not parse.
    """
    from dlcc.case import parse_case

    return parse_case(data, "(sweep)").model_dump(mode="json", exclude={"name", "description"})


def sweep_identity(base_case: dict, exact: bool, varied: list[str]) -> dict[str, Any]:
    """The record of a sweep of ``base_case`` (its controller applied) over the fields ``varied`` (dotted paths)."""
    from dlcc.sweep import set_field  # the sweep's own path walk (dlcc.sweep imports this module)

    case = case_record(base_case)
    for path in varied:  # the record holds every field, defaults filled: each varied path is there
        set_field(case, path, _VARIED)
    return {"exact_search": exact, "case": case}


def write_identity(table: Path, identity: dict[str, Any]) -> Path:
    """Write the record of the sweep whose table is ``table`` (whole or not at all)."""
    return write_text_atomic(identity_path(table), json.dumps(identity, indent=1, sort_keys=True) + "\n")


def check_resume(table: Path, identity: dict[str, Any]) -> None:
    """Refuse to resume ``table`` with a sweep other than the one its rows were computed for.

    Raises
    ------
    CaseFileError
        If its record is missing, unreadable, or differs from ``identity`` (the message names the first differing
        fields with both values).
    """
    record = identity_path(table)
    if not record.is_file():
        raise CaseFileError(f"cannot resume {table}: {record.name} beside it, the record of the case and settings its "
                            "rows were computed for, is missing; run without --resume to compute the table anew")
    try:
        before = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CaseFileError(f"cannot resume {table}: {record} is unreadable ({err})") from None
    differences = _differences(before, identity)
    if differences:
        shown = "; ".join(f"{path} = {now} now, {then} in its rows"
                          for path, then, now in differences[:_SHOWN_DIFFERENCES])
        more = len(differences) - _SHOWN_DIFFERENCES
        shown += f" (and {more} more)" if more > 0 else ""
        raise CaseFileError(f"cannot resume {table}: its rows were computed for another sweep: {shown}. Run without "
                            "--resume, or with another --out")


#: What stands in the record for a varied field's base value.
_VARIED = "(varied)"


class _Missing:
    def __repr__(self) -> str:
        return "(not set)"


_MISSING = _Missing()


def _differences(before: Any, now: Any, path: str = "") -> list[tuple[str, str, str]]:
    """The leaves where two JSON values differ: (dotted path, value before, value now), in document order."""
    if isinstance(before, dict) and isinstance(now, dict):
        found = []
        for key in [*before, *(k for k in now if k not in before)]:
            sub = f"{path}.{key}" if path else str(key)
            found += _differences(before.get(key, _MISSING), now.get(key, _MISSING), sub)
        return found
    if isinstance(before, list) and isinstance(now, list) and len(before) == len(now):
        return [d for i, (a, b) in enumerate(zip(before, now, strict=True)) for d in _differences(a, b, f"{path}.{i}")]
    if before == now:
        return []
    return [(path.removeprefix("case."), _shown(before), _shown(now))]


def _shown(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, dict | list) else repr(value)
    return text if len(text) <= _SHOWN_CHARACTERS else text[:_SHOWN_CHARACTERS - 1] + "…"
