"""The HTTP request and response models (pydantic), validated from the raw
body bytes; they are also what the OpenAPI schema documents."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from lutgen import COMMAND_AXES, CONE_COMMAND, axis

__all__ = ["COMMANDS", "MAX_BATCH", "BatchRequest", "BatchResponse", "BatchResponse3D",
           "QueryRequest", "QueryResponse", "QueryResponse3D", "error_list"]

#: Most states one batch request may hold (``create_app(max_batch=)`` lowers it).
MAX_BATCH = 100_000

FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0)]
NonNegFloat = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)]
Stance = Literal["right", "left"]
_STANCE = ('the current stance foot, "right" or "left" (3-D tables only; a left stance is '
           "answered by the mirror symmetry of the right-stance table)")


#: The command axes (lutgen.COMMAND_AXES): a request field each, of the same name.
COMMANDS = tuple(axis(n) for n in COMMAND_AXES)


class _Query(BaseModel):
    """One CoM state: ``x``, ``xdot`` for a 2-D table; with ``y``, ``ydot``
    (and ``stance``) for a 3-D one; a field per command axis."""

    model_config = ConfigDict(extra="forbid")
    x: FiniteFloat = Field(description="CoM position relative to the stance foot [m]")
    xdot: FiniteFloat = Field(description="CoM velocity [m/s]")
    y: FiniteFloat | None = Field(
        default=None, description="lateral CoM position relative to the stance foot, positive "
        "to the left [m]; required by a 3-D table, refused by a 2-D one")
    ydot: FiniteFloat | None = Field(
        default=None, description="lateral CoM velocity [m/s]; required by a 3-D table, "
        "refused by a 2-D one")
    stance: Stance | None = Field(default=None, description=_STANCE + '; null: "right"')
    t_elapsed: NonNegFloat | None = Field(
        default=None, description="time already spent in the current step [s]; null: the "
        "table's own bound T_s0 >= 0")


def _query_note(a: Any) -> str:
    if a.name == CONE_COMMAND:
        return (f"{a.meaning}, > 0; null: the table's own (none for a table without a cone). "
                "On a table without a cone or a mu axis: the table's plan where it stays "
                "inside the cone, else solved live with the cone (reason \"friction_cone\"); "
                "on a table with a mu axis, as any command")
    return (f"{a.meaning} [{a.units}]; null: the table's own. Off the table's {a.name} axis "
            f"(or unlike the single {a.name} of a table without one) the plan is solved live "
            f"for this {a.name}")


_QUERY_COMMANDS: dict[str, Any] = {a.name: (
    (PositiveFloat if a.positive else FiniteFloat) | None, Field(
    default=None, description=_query_note(a))) for a in COMMANDS}
QueryRequest = create_model("QueryRequest", __base__=_Query, __doc__=_Query.__doc__,
                            **_QUERY_COMMANDS)


class QueryResponse(BaseModel):
    """The policy's plan, the same numbers as ``Policy.query``."""

    T_s0: float = Field(description="remaining duration of the current step [s]")
    T_s1: float = Field(description="duration of the next step [s]")
    p: float = Field(description="next foothold relative to the CoM at touchdown [m]")
    source: str = Field(description='"table" (interpolated) or "live" (solved for this query)')
    reason: str = Field(description='why it went live: "out_of_domain", "critical_line", '
                        '"foothold_bound", "flagged_cell", "elapsed_bound", "friction_cone"; '
                        '"" for table answers')


class QueryResponse3D(BaseModel):
    """The policy's plan from a 3-D table, the same numbers as ``Policy.query``."""

    T_s0: float = Field(description="remaining duration of the current step [s]")
    T_s1: float = Field(description="duration of the next step [s]")
    p_x: float = Field(description="next sagittal foothold relative to the CoM at touchdown [m]")
    p_y: float = Field(description="next lateral foothold relative to the CoM at touchdown, "
                       "positive to the left [m]")
    source: str = Field(description='"table" (interpolated) or "live" (solved for this query)')
    reason: str = Field(description='why it went live; "" for table answers')


State2 = tuple[FiniteFloat, FiniteFloat]
State4 = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]


class _Batch(BaseModel):
    """Many CoM states: ``[x, xdot]`` rows for a 2-D table, ``[x, xdot, y,
    ydot]`` rows for a 3-D one; a field per command axis."""

    model_config = ConfigDict(extra="forbid")
    states: list[State2 | State4] = Field(
        min_length=1, max_length=MAX_BATCH,
        description=f"1 to {MAX_BATCH} states, all of one length: [[x, xdot], ...] [m, m/s] "
        "for a 2-D table, [[x, xdot, y, ydot], ...] for a 3-D one")
    stance: Stance | list[Stance] | None = Field(
        default=None, description=_STANCE + '; one for all states or one per state; null: '
        '"right"')
    t_elapsed: NonNegFloat | list[NonNegFloat] | None = Field(
        default=None, description="null, one number for all states, or one per state [s]")


_BATCH_COMMANDS: dict[str, Any] = {a.name: ((
    PositiveFloat | list[PositiveFloat] if a.positive else FiniteFloat | list[FiniteFloat])
    | None, Field(
    default=None, description=f"{a.meaning}{f' [{a.units}]' if a.units else ''}: null (the "
    "table's own; for mu, no cone), one number for all states, or one per state"))
    for a in COMMANDS}
BatchRequest = create_model("BatchRequest", __base__=_Batch, __doc__=_Batch.__doc__,
                            **_BATCH_COMMANDS)


class BatchResponse(BaseModel):
    """Arrays of the same length as ``states`` (a 2-D table)."""

    T_s0: list[float]
    T_s1: list[float]
    p: list[float]
    source: list[str]
    reason: list[str]


class BatchResponse3D(BaseModel):
    """Arrays of the same length as ``states`` (a 3-D table)."""

    T_s0: list[float]
    T_s1: list[float]
    p_x: list[float]
    p_y: list[float]
    source: list[str]
    reason: list[str]


def error_list(exc: RequestValidationError | ValidationError) -> list[dict[str, Any]]:
    # loc, msg and type only: never the input (it may be NaN or huge)
    out = []
    for e in list(exc.errors())[:20]:
        out.append({"loc": [str(v) for v in e.get("loc", ())], "msg": str(e.get("msg", "")),
                    "type": str(e.get("type", ""))})
    return out
