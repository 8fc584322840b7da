"""The arrays the compiled chain step runs on, declared once and filled in one place.

A chain (one :class:`~orchestrator.cosim.integrator.ChainIntegrator`, or each lane of a batch)
is handed to :mod:`orchestrator.cosim.lane_kernels` as arrays over its lanes (n: one for a
scalar run)::

    Y (10, n)     the state tuples as columns: theta1, theta2 [rad], omega1, omega2 [rad/s],
                  W_drive1, W_drive2, W_aero1, W_aero2, W_joint1, W_joint2 [J]
    S (2, n)      int8 JointStatus codes, axis 1 and axis 2
    P (11, 2, n)  per axis and lane: the rows of :data:`PARAMETERS`
    G (3, 4, n)   the stage table of the lane's deployment sequence (:func:`stage_table`)
    C (1 or n, k) dynamics coefficients, one row shared or one per lane (:func:`coefficients`)

and an event it logs is a row of :data:`EV_WIDTH` floats (columns ``EV_*``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..physics.dynamics import FullDynamics, PaperDynamics
from .sequences import Sequence as Sequence_

#: dynamics model codes (:func:`coefficients`)
FULL, PAPER_SYNCHRONOUS, PAPER_STEPWISE = 0, 1, 2

#: the rows of P: (name, value of axis i of a ChainIntegrator ``ig``); a row's index is the
#: constant of its upper-case name below (checked at import)
PARAMETERS = (
    ("stowed", lambda ig, i: ig.joints[i].stowed),                      # [rad]
    ("deployed", lambda ig, i: ig.joints[i].deployed),                  # [rad]
    ("damping", lambda ig, i: ig.joints[i].damping),                    # [N*m*s/rad]
    ("friction", lambda ig, i: ig.joints[i].friction),                  # [N*m]
    ("friction_speed", lambda ig, i: ig.joints[i].friction_speed),      # [rad/s]
    ("torque", lambda ig, i: ig.drives[i].torque),                      # [N*m]
    ("stall_torque", lambda ig, i: ig.drives[i].stall_torque),          # [N*m]
    ("free_speed", lambda ig, i: ig.drives[i].free_speed),              # [rad/s]
    ("travel", lambda ig, i: ig.travel_angles[i]),   # [rad] ends a stage (inf: none)
    ("latch", lambda ig, i: ig.joints[i].latch),                        # 1: latches, 0: stop
    ("motor", lambda ig, i: ig.drives[i].kind != "constant"),           # 1: DC-motor line
)
(STOWED, DEPLOYED, DAMPING, FRICTION, FRICTION_SPEED, TORQUE, STALL_TORQUE, FREE_SPEED, TRAVEL,
 LATCH, MOTOR) = range(11)
N_PARAMS = len(PARAMETERS)

#: rows of the stage table G (3, 4, n): for each held pattern p = held(axis 1) + 2 held(axis 2)
#: of a lane, its stage's trigger axis (-1: the last stage), whether the trigger is the axis's
#: arrival (fraction 1), and the axes released when it fires (bit i: axis i)
UNTIL_AXIS, UNTIL_ARRIVES, RELEASES = range(3)

#: columns of an event row: the lane, time [s], axis, kind (a contact code, or EV_RELEASE),
#: the rate before [rad/s], the mass matrix entries, the rates before and after, both angles
(EV_LANE, EV_TIME, EV_AXIS, EV_KIND, EV_OMEGA, EV_M11, EV_M12, EV_M22, EV_W1_BEFORE,
 EV_W2_BEFORE, EV_W1_AFTER, EV_W2_AFTER, EV_THETA1, EV_THETA2) = range(14)
EV_WIDTH = 14
#: an event row's kind beyond the contact codes: an axis released by the mode logic
EV_RELEASE = 3

_ROWS = {name: index for index, (name, _) in enumerate(PARAMETERS)}
if any(globals()[name.upper()] != index for name, index in _ROWS.items()) \
        or N_PARAMS != MOTOR + 1:
    raise ImportError("lane_layout: the P row constants do not match PARAMETERS")


def coefficients(model) -> tuple[int, np.ndarray]:
    """(model code, C) of a dynamics model whose fields are floats (one row) or (n,) arrays
    (a stacked model, one row per lane; :func:`stack_dynamics`)."""
    if isinstance(model, FullDynamics):
        cols = [model.m11, *model.m12, *model.m22, *(x for row in model.v for x in row)]
        code = FULL
    elif isinstance(model, PaperDynamics):
        cols = [model.M1, model.H1, model.I1, model.M2, model.H2, model.g]
        code = PAPER_SYNCHRONOUS if model.synchronous else PAPER_STEPWISE
    else:
        raise TypeError(f"the chain step needs FullDynamics or PaperDynamics, not "
                        f"{type(model).__name__}")
    n = max(np.size(c) for c in cols)
    return code, np.ascontiguousarray(
        np.column_stack([np.broadcast_to(np.asarray(c, dtype=float), (n,)) for c in cols]))


def stack_dynamics(models: Sequence):
    """One dynamics object for all lanes: the shared one if every lane has the same model, else
    the same class with each coefficient an (n,) array (lane k: element k)."""
    first = models[0]
    if all(m is first or m == first for m in models):
        return first
    kinds = {(type(m), getattr(m, "synchronous", None)) for m in models}
    if len(kinds) > 1:
        raise ValueError("lanes of one batch need the same dynamics model")

    def stack(values):
        if isinstance(values[0], tuple):
            return tuple(stack([v[i] for v in values]) for i in range(len(values[0])))
        if isinstance(values[0], bool):
            return values[0]
        return np.array(values, dtype=float)

    return dataclasses.replace(first, **{f.name: stack([getattr(m, f.name) for m in models])
                                         for f in dataclasses.fields(first)})


def stage_table(sequence: Sequence_) -> np.ndarray:
    """The stage table of one lane (G[:, :, lane], int8 (3, 4)): for each held pattern
    p = held(axis 1) + 2 held(axis 2), the stage's trigger axis (-1: none), whether the
    trigger is that axis's arrival, and the axes its end releases (bit i: axis i)."""
    out = np.zeros((3, 4), dtype=np.int8)
    for p in range(4):
        k = sequence.stage_of((bool(p & 1), bool(p & 2)))
        until = sequence.stages[k].until
        if until is None:
            out[UNTIL_AXIS, p] = -1
            continue
        out[UNTIL_AXIS, p] = until.axis
        out[UNTIL_ARRIVES, p] = until.fraction == 1.0
        out[RELEASES, p] = sum(1 << i for i in sequence.released_after(k))
    return out


def lane_arrays(integrators: Sequence) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """(model code, C, P, G) of the chains ``integrators`` (ChainIntegrator objects), one lane
    each, in order."""
    model, C = coefficients(stack_dynamics([ig.dynamics for ig in integrators]))
    P = np.ascontiguousarray(np.array(
        [[[get(ig, i) for ig in integrators] for i in (0, 1)] for _, get in PARAMETERS],
        dtype=float).reshape(N_PARAMS, 2, -1))
    tables: dict[int, np.ndarray] = {}   # lanes share their sequence objects: one table each
    for ig in integrators:
        if id(ig.sequence) not in tables:
            tables[id(ig.sequence)] = stage_table(ig.sequence)
    G = np.ascontiguousarray(np.stack([tables[id(ig.sequence)] for ig in integrators], axis=-1))
    return model, C, P, G
