"""The attached strip loads of many states, compiled: every state summed on its own.

``PanelModel`` keeps the lattice solution of each strip as quadratic forms in the state
s = (v_air_w, omega_w) (6,), folded onto the 21 products s_a s_b, a <= b (``panel`` module
docstring). For a batch of states this kernel writes, per state i,

    u[i, j, :]   = sum_k s_ik U[k, 3j:3j+3]           mid-chord air velocity of strip j [m/s]
    att[i, j, :] = sum_p (s_ia s_ib)_p Q[p, 12j:12j+12]   rho-less strip loads [F, M]

(W axes), the reverse lattice's six columns only for a state with a strip that sees flow
from the TE (u_x > 0, or not a number): the other states leave them unwritten, and
``strip_kernel.blend`` reads them only for such a strip.

Why a loop and not one matrix product over the batch: BLAS chooses its micro-kernels (and so
the rounding of a row's sums) by the shape of the whole product, and the path (forward
columns only, or both lattices) was chosen for the whole batch; a state's last bits then
depended on which other states shared its batch, so a batch lane next to a failing one could
differ from the same lane without it. Here every sum runs in one fixed order per state.
"""

from __future__ import annotations

import numpy as np

from ...compiled import jit, refresh_cache


@jit
def attached_inputs(s, rows, cols, umid_t, qt, qt_fwd, u, att):
    """Fill ``u`` (n, ns, 3) and ``att`` (n, ns, 12) for the states ``s`` (n, 6).

    ``rows``, ``cols`` (21,): the factors of product p, s_rows[p] * s_cols[p]; ``umid_t``
    (6, 3 ns): the rigid-velocity map of the mid-chord points; ``qt`` (21, 12 ns): the folded
    forms, per strip six forward then six reverse columns; ``qt_fwd`` (21, 6 ns): the forward
    columns alone (the same numbers, contiguous)."""
    n, ns = u.shape[0], u.shape[1]
    n_p = rows.shape[0]
    ss = np.empty(n_p)
    acc = np.empty(12 * ns)
    for i in range(n):
        te = False
        for j in range(ns):
            for c in range(3):
                x = 0.0
                for k in range(6):
                    x += s[i, k] * umid_t[k, 3 * j + c]
                u[i, j, c] = x
            if not u[i, j, 0] <= 0.0:
                te = True
        for p in range(n_p):
            ss[p] = s[i, rows[p]] * s[i, cols[p]]
        forms, width = (qt, 12) if te else (qt_fwd, 6)
        size = width * ns
        for m in range(size):
            acc[m] = 0.0
        for p in range(n_p):   # per entry the sum over p in order (vectorised over m)
            f = ss[p]
            for m in range(size):
                acc[m] += f * forms[p, m]
        for j in range(ns):
            for c in range(width):
                att[i, j, c] = acc[width * j + c]


refresh_cache(__name__, [])
