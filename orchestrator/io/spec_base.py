"""The vocabulary every spec model shares: the strict base model (unknown keys rejected, all
numbers finite, frozen) and the bounded number types (SI units; the bound is what an error
message states)."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_-]{0,63}$"   # never starts with '-' (no option)
PathText = Annotated[str, Field(min_length=1, max_length=4096, pattern=r"^[^\x00]*$")]

Name = Annotated[str, Field(pattern=NAME_PATTERN)]
Coord = Annotated[float, Field(ge=-100, le=100)]         # a position [m]
Vec3 = tuple[Coord, Coord, Coord]
Dir3 = tuple[Annotated[float, Field(ge=-1e3, le=1e3)], Annotated[float, Field(ge=-1e3, le=1e3)],
             Annotated[float, Field(ge=-1e3, le=1e3)]]  # a direction (normalised on load)
Row3 = tuple[Annotated[float, Field(ge=-2, le=2)], Annotated[float, Field(ge=-2, le=2)],
             Annotated[float, Field(ge=-2, le=2)]]      # a row of a rotation matrix
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Mass = Annotated[float, Field(gt=0, le=1000)]            # [kg]
Length = Annotated[float, Field(gt=0, le=100)]           # [m]
InertiaEntry = Annotated[float, Field(ge=-1e12, le=1e12)]
Moment = Annotated[float, Field(ge=0, le=1e4)]           # damping, friction [N*m(*s/rad)]
Seconds = Annotated[float, Field(gt=0, le=1e4)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)
