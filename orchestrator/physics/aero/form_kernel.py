"""The attached strip loads of many states, compiled: every state summed on its own.

``PanelModel`` keeps the lattice solution of each strip as quadratic forms in the state
s = (v_air_w, omega_w) (6,), folded onto the 21 products s_a s_b, a <= b (``panel`` module
docstring). For a batch of states this kernel writes, per state i,

    u[i, j, :]   = sum_k s_ik U[k, 3j:3j+3]           mid-chord air velocity of strip j [m/s]
    att[i, j, :] = sum_p (s_ia s_ib)_p Q[p, 12j:12j+12]   rho-less strip loads [F, M]

(W axes), the reverse lattice's six columns only for a state with a strip that sees flow
from the TE (u_x > 0, or not a number): the other states leave them unwritten, and
``strip_kernel.blend`` reads them only for such a strip. A state whose every strip is fully
separated (its ``separated.separation_measure`` at or above ``sep_floor``, the separation
weight's last node: weight 1) leaves its ``att`` row unwritten: the blend weighs attached
loads by 1 - weight and reads none of weight 0 (in a deployment at 40 m/s 80-97 % of the
states, where these sums are a third of the hinge moments' cost).

Why a loop and not one matrix product over the batch: BLAS chooses its micro-kernels (and so
the rounding of a row's sums) by the shape of the whole product, and the path (forward
columns only, or both lattices) was chosen for the whole batch; a state's last bits then
depended on which other states shared its batch, so a batch lane next to a failing one could
differ from the same lane without it. Here every sum runs in one fixed order per state.
"""

from __future__ import annotations

import math

import numpy as np

from ...compiled import jit, refresh_cache
from . import separated

_measure = jit(separated.separation_measure)


@jit
def attached_inputs(s, rows, cols, umid_t, qt, qt_fwd, chord, sep_floor, u, att):
    """Fill ``u`` (n, ns, 3) and ``att`` (n, 12 ns: the (n, ns, 12) loads' rows) for the
    states ``s`` (n, 6).

    ``rows``, ``cols`` (21,): the factors of product p, s_rows[p] * s_cols[p]; ``umid_t``
    (6, 3 ns): the rigid-velocity map of the mid-chord points; ``qt`` (21, 12 ns): the folded
    forms, per strip six forward then six reverse columns; ``qt_fwd`` (21, 6 ns): the forward
    columns alone (the same numbers, contiguous); ``chord`` (ns,) [m] and ``sep_floor``: the
    strips' chords and the separation measure from which a strip is fully separated (inf:
    every state's loads are written)."""
    n, ns = u.shape[0], u.shape[1]
    n_p = rows.shape[0]
    ss = np.empty(n_p)
    acc = np.empty(6 * ns)
    for i in range(n):
        s0, s1, s2, s3, s4, s5 = s[i, 0], s[i, 1], s[i, 2], s[i, 3], s[i, 4], s[i, 5]
        te = False
        for j in range(ns):
            for c in range(3):
                m = 3 * j + c   # the sum over the state's six entries, in order
                u[i, j, c] = (((((0.0 + s0 * umid_t[0, m]) + s1 * umid_t[1, m])
                                + s2 * umid_t[2, m]) + s3 * umid_t[3, m])
                              + s4 * umid_t[4, m]) + s5 * umid_t[5, m]
            if not u[i, j, 0] <= 0.0:
                te = True
        if sep_floor < math.inf:
            separated_all = True
            for j in range(ns):
                if not _measure(u[i, j, 1], -u[i, j, 0], s5, chord[j]) >= sep_floor:
                    separated_all = False
                    break
            if separated_all:
                continue
        for p in range(n_p):
            ss[p] = s[i, rows[p]] * s[i, cols[p]]
        if te:
            _superpose(ss, qt, 12 * ns, att[i])
        else:
            _superpose(ss, qt_fwd, 6 * ns, acc)
            for j in range(ns):
                for c in range(6):
                    att[i, 12 * j + c] = acc[6 * j + c]


@jit
def _superpose(ss, forms, size, acc):
    """acc[m] = sum_p ss[p] forms[p, m] for m < size, each sum in the order of p: three terms
    per pass over acc (a pass per term spent its time loading and storing acc)."""
    n_p = ss.shape[0]
    for m in range(size):
        acc[m] = 0.0
    p = 0
    while p + 3 <= n_p:
        f0, f1, f2 = ss[p], ss[p + 1], ss[p + 2]
        for m in range(size):
            acc[m] = ((acc[m] + f0 * forms[p, m]) + f1 * forms[p + 1, m]) + f2 * forms[p + 2, m]
        p += 3
    while p < n_p:
        f0 = ss[p]
        for m in range(size):
            acc[m] += f0 * forms[p, m]
        p += 1


refresh_cache(__name__, [separated])
