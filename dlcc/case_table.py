"""The base of every table of a case file: unknown keys are errors, values are final, and a number is a number.

pydantic's lax mode turns ``true`` into 1.0 and ``"1.2"`` into 1.2; in a case file those are mistakes (a link of
length ``true`` once ran as 1 m and moved C from 0.549 to 0.650), so a field that takes numbers refuses booleans
and text, in lists too. inf and nan are refused in every number.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError


def _types_in(annotation: Any) -> set[type]:
    """Every type a field's annotation admits, through Annotated, unions, Literal values and containers."""
    origin = get_origin(annotation)
    if origin is Literal:
        return {type(v) for v in get_args(annotation)}
    if origin is Annotated:
        return _types_in(get_args(annotation)[0])
    if origin is None:
        return {annotation} if isinstance(annotation, type) else set()
    out = {origin} if isinstance(origin, type) else set()
    for arg in get_args(annotation):
        out |= _types_in(arg)
    return out


def _check_numbers(value: Any, types: set[type]) -> None:
    if isinstance(value, bool) and bool not in types:
        raise ValueError(f"must be a number, not {str(value).lower()}")
    if isinstance(value, str) and str not in types:
        raise ValueError(f"must be a number, not the text {value!r}")
    if isinstance(value, (list, tuple)):
        for item in value:
            _check_numbers(item, types)


class CaseTable(BaseModel):
    """A table of a case file (module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _numbers_are_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            errors = []
            for name, value in data.items():
                field = cls.model_fields.get(name)
                types = _types_in(field.annotation) if field is not None else set()
                if types & {int, float}:  # a field that takes numbers (and maybe more: a list of them, None)
                    try:
                        _check_numbers(value, types)
                    except ValueError as err:
                        errors.append(InitErrorDetails(type=PydanticCustomError("number", str(err)), loc=(name,),
                                                       input=value))
            if errors:
                raise ValidationError.from_exception_data(cls.__name__, errors)
        return data
