"""Deployment sequences as data: the one table of deployment modes.

A mode is a sequence of stages. Stage k drives the axes ``driven``; the axes it drives that the
stage before did not are released from their stowed lock when it starts (they rest on the
stowed stop until their drive pushes them off). A stage ends when its trigger ``until`` fires:
axis ``until.axis`` reaching the fraction ``until.fraction`` of its travel from the stowed to
the deployed angle, ``theta = stowed + fraction (deployed - stowed)`` [rad], while rising.
``fraction = 1`` is the axis's deployed latch or stop contact itself (the impact); a fraction
below 1 is a crossing located inside the step like a contact, with no impact. The last stage has
no trigger. Axis index 0 is the non-fixed axis 1, index 1 the fixed axis 2.

A trigger fraction may name a case parameter (:class:`Param`, a spec field of the same name with
the range stated here); :meth:`Sequence.resolve` puts the case's value in.

:data:`SEQUENCES` is read by the spec (``mode`` choices and parameters), the scalar and batched
integrators, the Fluent UDF (rendered into C data by :mod:`orchestrator.io.fluent`) and the
README's mode table (:func:`mode_table`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Until:
    """Stage trigger: ``axis`` (0, 1) reaches ``fraction`` of its travel (1: its deployed
    contact); a string names a :class:`Param` of the sequence."""

    axis: int
    fraction: float | str = 1.0


@dataclass(frozen=True)
class Stage:
    """Axes driven in the stage (those new to it are released at its start), and its trigger
    (None: the last stage)."""

    driven: tuple[int, ...]
    until: Until | None = None


@dataclass(frozen=True)
class Param:
    """A case parameter of a sequence: spec field ``name``, a plain number in the open interval
    (low, high)."""

    name: str
    low: float
    high: float
    doc: str


@dataclass(frozen=True)
class Sequence:
    """A deployment mode: its name (the spec's ``mode``), a one-line description, its stages and
    the case parameters its triggers name."""

    name: str
    doc: str
    stages: tuple[Stage, ...]
    params: tuple[Param, ...] = ()

    def __post_init__(self):
        stages = self.stages
        if not stages or not stages[0].driven or stages[-1].until is not None:
            raise ValueError(f"{self.name}: the first stage drives an axis, the last has no "
                             "trigger")
        for a, b in zip(stages, stages[1:]):
            if a.until is None or a.until.axis not in a.driven or not set(a.driven) < set(b.driven):
                raise ValueError(f"{self.name}: a stage ends on one of its own axes and the next "
                                 "drives more axes")
        names = {p.name for p in self.params}
        for s in stages[:-1]:
            f = s.until.fraction
            if (f not in names) if isinstance(f, str) else not 0.0 < f <= 1.0:
                raise ValueError(f"{self.name}: trigger fraction {f!r} is neither in (0, 1] nor "
                                 "a parameter")

    @property
    def first_axes(self) -> tuple[int, ...]:
        """Axes driven from t = 0."""
        return self.stages[0].driven

    @property
    def concurrent(self) -> bool:
        """Both axes move at once at some time: the first stage drives both, or a stage ends
        before its axis arrives (the paper's coupled equations apply)."""
        return len(self.stages[0].driven) > 1 or any(
            s.until is not None and s.until.fraction != 1.0 for s in self.stages)

    def resolve(self, values: Mapping[str, float | None]) -> Sequence:
        """This sequence with the parameters' values from ``values`` as trigger fractions."""
        def fraction(f):
            if not isinstance(f, str):
                return f
            if values.get(f) is None:
                raise ValueError(f"mode {self.name} needs {f}")
            return float(values[f])

        stages = tuple(replace(s, until=None if s.until is None else
                               replace(s.until, fraction=fraction(s.until.fraction)))
                       for s in self.stages)
        return replace(self, stages=stages, params=())

    def stage_of(self, held: tuple[bool, ...]) -> int:
        """Index of the current stage, given which axes are still held: the last stage whose
        axes are all released (stages only add axes)."""
        k = 0
        for n, s in enumerate(self.stages[1:], 1):
            if any(held[i] for i in s.driven):
                break
            k = n
        return k

    def trigger_angle(self, k: int, joints) -> float:
        """Angle [rad] at which stage ``k``'s trigger fires, ``stowed + fraction (deployed -
        stowed)`` of its axis (``joints[axis]`` has ``stowed`` and ``deployed`` [rad])."""
        until = self.stages[k].until
        j = joints[until.axis]
        return j.stowed + until.fraction * (j.deployed - j.stowed)

    def released_after(self, k: int) -> tuple[int, ...]:
        """Axes released when stage ``k`` ends (ascending)."""
        return tuple(sorted(set(self.stages[k + 1].driven) - set(self.stages[k].driven)))


def _table(*sequences: Sequence) -> dict[str, Sequence]:
    return {s.name: s for s in sequences}


#: the deployment modes, by spec name
SEQUENCES: dict[str, Sequence] = _table(
    Sequence("synchronous", "both axes driven from t = 0", (Stage((0, 1)),)),
    Sequence("nonfixed-first", "axis 1 to its latch, then axis 2",
             (Stage((0,), Until(0)), Stage((0, 1)))),
    Sequence("fixed-first", "axis 2 to its latch, then axis 1",
             (Stage((1,), Until(1)), Stage((0, 1)))),
    Sequence("staggered", "axis 1 from t = 0, axis 2 once axis 1 has done a fraction of its travel",
             (Stage((0,), Until(0, "stagger_fraction")), Stage((0, 1))),
             (Param("stagger_fraction", 0.0, 1.0,
                    "that fraction of axis 1's travel, stowed to deployed"),)),
)


def sequence_of(mode: str, values: Mapping[str, float | None] | None = None) -> Sequence:
    """The resolved sequence of ``mode`` with its parameters from ``values`` (spec fields)."""
    return SEQUENCES[str(getattr(mode, "value", mode))].resolve(values or {})


def mode_table() -> str:
    """The README's markdown table of the modes, generated from :data:`SEQUENCES`."""
    rows = ["| mode | sequence | parameters |", "|---|---|---|"]
    for s in SEQUENCES.values():
        params = "; ".join(f"`{p.name}` in ({p.low:g}, {p.high:g}): {p.doc}" for p in s.params)
        rows.append(f"| `{s.name}` | {s.doc} | {params or '-'} |")
    return "\n".join(rows)
