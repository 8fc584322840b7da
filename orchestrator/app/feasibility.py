"""The feasible region of constant drive torques, mapped adaptively (no physics in here).

For one case, ``F = {(T1, T2) in [0, cap]^2 : the wing deploys by t_max}``. ``F`` need not be
monotone: in synchronous mode more T2 can make the deployment *fail* (the plate flips early and
loads axis 1 while it is still far from its stop), so F may have bands, holes and islands, and a
search that assumes "more torque never hurts" returns a wrong minimum.

The map is built on a lattice of spacing ``unit`` [N*m] (the stated resolution, <= the requested
one) over [0, cap]^2:

1. a coarse grid of ``grid`` x ``grid`` samples;
2. quadtree refinement: every cell whose samples (corners, and any sample on its edges or inside)
   disagree is split in four, down to cells of size ``topology`` [N*m];
3. boundary location: on every edge of a remaining mixed cell, the change of outcome is bisected
   down to one lattice unit, so the boundary crossings on the ``topology`` grid are known to the
   resolution; steps 2-3 repeat until no cell changes;
4. a cell whose samples all agree is taken to be uniform. That is the one assumption of the
   map, and its size is stated: a feasible island smaller than the cell that holds it would be
   missed. The certificate of a minimum (``Certificate.spacing``) is the largest such cell
   below the reported level.

``evaluate`` is any function from an (n, 2) array of torque pairs [N*m] to (deployed, deploy
time [s]) arrays; the map asks for whole batches (one per refinement round), so a batched or
distributed co-simulation can serve it. Torques are SI (N*m) throughout; index ``i`` is T1,
``j`` is T2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]

UNKNOWN, FAILS, DEPLOYS = -1, 0, 1


@dataclass(frozen=True)
class MapSettings:
    """Resolution of a map; torques in N*m.

    ``cap``: the map covers [0, cap]^2. ``grid``: coarse samples per axis (spacing
    cap / (grid - 1)). ``topology``: size of the smallest cells of the quadtree (cells with
    disagreeing samples are split down to it). ``resolution``: boundary crossings and minima are
    located to the lattice unit, the largest cap / (grid - 1) / 2^k <= resolution.
    ``certify``: the square below a reported minimum is covered by cells of at most
    level / certify (and never coarser than the coarse grid).
    """

    cap: float = 100.0
    grid: int = 11
    topology: float = 5.0
    resolution: float = 0.1
    certify: int = 4

    def __post_init__(self):
        checks = [("cap", self.cap > 0 and math.isfinite(self.cap), "> 0"),
                  ("grid", 3 <= self.grid <= 201, "3..201"),
                  ("resolution", 0 < self.resolution <= self.cap / (self.grid - 1),
                   f"in (0, cap / (grid - 1) = {self.cap / (self.grid - 1):g}]"),
                  ("topology", self.resolution <= self.topology, ">= resolution"),
                  ("certify", 1 <= self.certify <= 64, "1..64")]
        for name, ok, allowed in checks:
            if not ok:
                raise ValueError(f"{name}: must be {allowed}, got {getattr(self, name)}")

    @property
    def levels(self) -> int:
        """Halvings from the coarse spacing to the lattice unit."""
        coarse = self.cap / (self.grid - 1)
        return max(0, math.ceil(math.log2(coarse / self.resolution) - 1e-12))

    @property
    def unit(self) -> float:
        return self.cap / (self.grid - 1) / 2 ** self.levels


@dataclass
class Certificate:
    """Evidence for a minimum: every sample below ``level`` [N*m] fails, and the region below
    it is covered by cells of at most ``spacing`` [N*m] whose samples all fail."""

    level: float
    samples_below: int
    spacing: float

    def describe(self) -> str:
        return (f"certified to {self.spacing:.3g} N*m ({self.samples_below} samples below, "
                "none deploys)")


@dataclass
class Leaf:
    i: int
    j: int
    s: int              # size in lattice units


class FeasibilityMap:
    """Adaptive map of F over [0, cap]^2 (see the module docstring).

    ``state[i, j]`` is UNKNOWN, FAILS or DEPLOYS at (i * unit, j * unit) N*m and ``time[i, j]``
    the deployment time [s] where it deploys.
    """

    def __init__(self, evaluate: Evaluate, settings: MapSettings = MapSettings(),
                 progress: Callable[[int], None] | None = None):
        self.settings = settings
        self.unit = settings.unit
        self.coarse = 2 ** settings.levels                     # coarse spacing in units
        self.n = (settings.grid - 1) * self.coarse + 1
        self.top = max(1, 2 ** int(math.floor(math.log2(max(settings.topology / self.unit,
                                                                1.0)))))
        self.top = min(self.top, self.coarse)
        self._evaluate = evaluate
        self._progress = progress
        self.state = np.full((self.n, self.n), UNKNOWN, dtype=np.int8)
        self.time = np.full((self.n, self.n), np.nan)
        self.rounds: list[int] = []                            # samples per evaluation round
        c = self.coarse
        self.leaves = [Leaf(i, j, c) for i in range(0, self.n - 1, c)
                       for j in range(0, self.n - 1, c)]
        self._raster: np.ndarray | None = None

    def detach(self) -> FeasibilityMap:
        """Forget the evaluator (e.g. one bound to threads, which does not pickle): the map is
        read-only from then on."""
        self._evaluate = _detached
        return self

    # -- sampling -----------------------------------------------------------------------------
    @property
    def evaluations(self) -> int:
        return int(np.count_nonzero(self.state != UNKNOWN))

    def sample(self, idx) -> int:
        """Evaluate the lattice points ``idx`` ((k, 2) ints) not yet known; returns how many."""
        idx = np.unique(np.asarray(idx, dtype=np.int64).reshape(-1, 2), axis=0)
        if len(idx) == 0:
            return 0
        idx = idx[self.state[idx[:, 0], idx[:, 1]] == UNKNOWN]
        if len(idx) == 0:
            return 0
        deployed, times = self._evaluate(idx * self.unit)
        deployed = np.asarray(deployed, dtype=bool)
        self.state[idx[:, 0], idx[:, 1]] = np.where(deployed, DEPLOYS, FAILS)
        self.time[idx[:, 0], idx[:, 1]] = np.where(deployed, np.asarray(times, float), np.nan)
        self.rounds.append(len(idx))
        self._raster = None
        if self._progress is not None:
            self._progress(len(idx))
        return len(idx)

    def build(self) -> FeasibilityMap:
        """Coarse grid, then refinement and boundary location until nothing changes."""
        c = self.coarse
        g = np.arange(0, self.n, c)
        self.sample(np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2))
        self.settle()
        return self

    def settle(self, limit: int = 10_000) -> None:
        """Alternate quadtree splits and edge bisection until no new sample is needed."""
        for _ in range(limit):
            if self._split(lambda leaf: leaf.s > self.top and self._mixed(leaf)):
                continue
            if not self._bisect_edges():
                return

    def split_below(self, level: float, spacing: float) -> int:
        """Split every cell that reaches below ``level`` [N*m] and is larger than ``spacing``
        (the certificate's coverage); then settle. Returns the samples added."""
        before = self.evaluations
        s_max = max(1, 2 ** int(math.floor(math.log2(max(spacing / self.unit, 1.0)))))
        lv = level / self.unit
        while self._split(lambda leaf: leaf.s > s_max and max(leaf.i, leaf.j) < lv):
            pass
        self.settle()
        return self.evaluations - before

    def _mixed(self, leaf: Leaf) -> bool:
        sub = self.state[leaf.i:leaf.i + leaf.s + 1, leaf.j:leaf.j + leaf.s + 1]
        known = sub[sub != UNKNOWN]
        return known.size > 0 and known.min() != known.max()

    def _split(self, which) -> bool:
        chosen, keep = [], []
        for leaf in self.leaves:
            (chosen if which(leaf) else keep).append(leaf)
        if not chosen:
            return False
        new_pts = []
        for leaf in chosen:
            h = leaf.s // 2
            for di in (0, h):
                for dj in (0, h):
                    keep.append(Leaf(leaf.i + di, leaf.j + dj, h))
            i, j = leaf.i, leaf.j
            new_pts += [(i + h, j + h), (i + h, j), (i + h, j + leaf.s), (i, j + h),
                        (i + leaf.s, j + h)]
        self.leaves = keep
        self.sample(new_pts)
        return True

    def _bisect_edges(self) -> bool:
        """One bisection round on every edge of a mixed cell; True if anything was sampled."""
        todo = set()
        for leaf in self.leaves:
            if leaf.s < 2 or not self._mixed(leaf):
                continue
            i, j, s = leaf.i, leaf.j, leaf.s
            for jj in (j, j + s):
                todo.update((i + k, jj) for k in _gaps(self.state[i:i + s + 1, jj]))
            for ii in (i, i + s):
                todo.update((ii, j + k) for k in _gaps(self.state[ii, j:j + s + 1]))
        return self.sample(sorted(todo)) > 0

    # -- reading the map ----------------------------------------------------------------------
    def samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(T1, T2 [N*m], deployed, deploy time [s]) of every evaluated pair."""
        i, j = np.nonzero(self.state != UNKNOWN)
        return (i * self.unit, j * self.unit, self.state[i, j] == DEPLOYS, self.time[i, j])

    def known(self) -> np.ndarray:
        """FAILS / DEPLOYS where sampled or inside a cell whose samples all agree (the map's
        assumption), UNKNOWN inside mixed cells."""
        out = self.state.copy()
        for leaf in self.leaves:
            if leaf.s > 1 and not self._mixed(leaf):
                sub = out[leaf.i:leaf.i + leaf.s + 1, leaf.j:leaf.j + leaf.s + 1]
                known = sub[sub != UNKNOWN]
                if known.size:
                    sub[sub == UNKNOWN] = known[0]
        return out

    def raster(self) -> np.ndarray:
        """Deploys (True) / fails (False) at every lattice point: :meth:`known`, and inside mixed
        cells the linear interpolation of the samples' outcomes (0/1) taken at 1/2."""
        if self._raster is not None:
            return self._raster
        out = self.known()
        gap = np.argwhere(out == UNKNOWN)
        if len(gap):
            from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

            pts = np.argwhere(self.state != UNKNOWN)
            vals = (self.state[pts[:, 0], pts[:, 1]] == DEPLOYS).astype(float)
            d = pts[1:] - pts[0]   # a triangulation needs samples that are not all on a line
            spread = len(pts) >= 3 and bool(np.any(d[:, 0] * d[-1, 1] - d[:, 1] * d[-1, 0]))
            v = LinearNDInterpolator(pts, vals)(gap) if spread else np.full(len(gap), np.nan)
            bad = ~np.isfinite(v)
            if bad.any():
                v[bad] = NearestNDInterpolator(pts, vals)(gap[bad])
            out[gap[:, 0], gap[:, 1]] = np.where(v > 0.5, DEPLOYS, FAILS)
        self._raster = out == DEPLOYS
        return self._raster

    def cell_size_below(self, level: float) -> float:
        """Largest cell [N*m] reaching below ``level`` whose samples all fail (the certificate's
        spacing); 0 if there is none."""
        lv = level / self.unit
        sizes = [leaf.s for leaf in self.leaves if max(leaf.i, leaf.j) < lv - 1e-9]
        return max(sizes, default=0) * self.unit

    def hazard(self) -> np.ndarray:
        """The "more torque fails" zone: lattice points that fail although a sampled pair <= them
        on both axes deploys. Counted where the map knows they fail (sampled, or in a cell whose
        samples all fail), and inside mixed cells where a sampled failure of that kind lies
        within one cell (so that an interpolated boundary alone never makes a hazard)."""
        from scipy import ndimage

        ok = self.state == DEPLOYS
        below = np.logical_or.accumulate(np.logical_or.accumulate(ok, axis=0), axis=1)
        known = self.known()
        evidence = below & (self.state == FAILS)
        near = ndimage.maximum_filter(evidence, size=2 * self.top + 1)
        return below & ((known == FAILS) | ((known == UNKNOWN) & ~self.raster() & near))

    def hazard_evidence(self) -> tuple[tuple[float, float], tuple[float, float]] | None:
        """The closest evaluated pair (deploys at y, fails at x >= y): direct evidence that more
        torque fails, or None."""
        ok = self.state == DEPLOYS
        below = np.logical_or.accumulate(np.logical_or.accumulate(ok, axis=0), axis=1)
        bad = np.argwhere(below & (self.state == FAILS))
        if len(bad) == 0:
            return None
        good = np.argwhere(ok)
        best = None
        for x in bad[np.argsort(bad.sum(axis=1))][:200]:
            dom = good[(good[:, 0] <= x[0]) & (good[:, 1] <= x[1])]
            d = np.abs(dom - x).sum(axis=1)
            k = int(np.argmin(d))
            if best is None or d[k] < best[0]:
                best = (d[k], dom[k], x)
        _, y, x = best
        u = self.unit
        return (y[0] * u, y[1] * u), (x[0] * u, x[1] * u)

    def topology(self) -> dict[str, int]:
        """Connected parts of F (``regions``) and failing parts enclosed by F (``holes``), from
        the raster (F 8-connected, its complement 4-connected: the dual pair, so that a
        diagonal contact never counts twice). A part counts only if a sample of its own outcome
        lies in it and it spans more than a 2 x 2 block of lattice points: a blob made by
        interpolating around one sample is below the map's resolution, not evidence."""
        from scipy import ndimage

        r = self.raster()

        def parts(mask, outcome, structure):
            lab, n = ndimage.label(mask, structure=structure)
            sizes = np.bincount(lab.ravel(), minlength=n + 1)
            sampled = set(np.unique(lab[self.state == outcome])) - {0}
            return lab, {k for k in sampled if sizes[k] > 4}

        _, regions = parts(r, DEPLOYS, np.ones((3, 3), dtype=int))
        lab, failing = parts(~r, FAILS, None)
        edge = set(np.unique(lab[0, :])) | set(np.unique(lab[:, 0])) | \
            set(np.unique(lab[-1, :])) | set(np.unique(lab[:, -1]))
        return {"regions": len(regions), "holes": len(failing - edge)}

    def boundary(self) -> list[np.ndarray]:
        """The boundary of F as polylines [(k, 2) arrays of (T1, T2) in N*m]."""
        import contourpy

        r = self.raster().astype(float)
        t = np.arange(self.n) * self.unit
        gen = contourpy.contour_generator(t, t, r.T, name="serial")
        return [np.asarray(line) for line in gen.lines(0.5)]


def _detached(pairs: np.ndarray):
    raise RuntimeError("this map was detached from its evaluator (FeasibilityMap.detach)")


def _gaps(line: np.ndarray):
    """Midpoints (indices) between consecutive known entries of ``line`` that disagree."""
    known = np.flatnonzero(line != UNKNOWN)
    if len(known) < 2:
        return
    vals = line[known]
    for a, b, va, vb in zip(known[:-1], known[1:], vals[:-1], vals[1:]):
        if va != vb and b - a > 1:
            yield (a + b) // 2


@dataclass
class Margins:
    """How far each torque of a pair may fall and rise (the other held) and still deploy
    [N*m]; ``to_cap``/``to_zero`` say that the margin reaches the map's edge."""

    T1_down: float
    T1_up: float
    T2_down: float
    T2_up: float
    to_zero: tuple[bool, bool] = (False, False)
    to_cap: tuple[bool, bool] = (False, False)

    def describe(self) -> str:
        def side(v, edge, sign):
            return f"{sign}{v:.3g}{'(edge)' if edge else ''}"
        return (f"T1 {side(self.T1_down, self.to_zero[0], '-')}/"
                f"{side(self.T1_up, self.to_cap[0], '+')}, "
                f"T2 {side(self.T2_down, self.to_zero[1], '-')}/"
                f"{side(self.T2_up, self.to_cap[1], '+')} N*m")


def _runs(r: np.ndarray, axis: int, reverse: bool) -> np.ndarray:
    """Number of consecutive True entries starting at each entry along ``axis``."""
    a = np.moveaxis(r, axis, 0)
    if not reverse:
        a = a[::-1]
    out = np.zeros(a.shape, dtype=np.int64)
    run = np.zeros(a.shape[1:], dtype=np.int64)
    for k in range(a.shape[0]):
        run = np.where(a[k], run + 1, 0)
        out[k] = run
    if not reverse:
        out = out[::-1]
    return np.moveaxis(out, 0, axis)


@dataclass
class Minima:
    """Minima read from a settled map, each as a lattice index pair (or None); ``robust``: the
    sampled deploying pair within 10 % of the min-max level whose smallest run of deploying
    lattice points along its row and column (either way) is longest."""

    minmax: tuple[int, int] | None
    minsum: tuple[int, int] | None
    certificate: Certificate | None
    robust: tuple[int, int] | None
    probes: int = 0
    notes: list[str] = field(default_factory=list)


def _all_runs(fmap: FeasibilityMap):
    r = fmap.raster()
    return [_runs(r, 0, True), _runs(r, 0, False), _runs(r, 1, True), _runs(r, 1, False)]


def find_minima(fmap: FeasibilityMap, robust_within: float = 0.10,
                max_probes: int = 200) -> Minima:
    """Minima of a settled map: the smallest max(T1, T2) and the smallest T1 + T2.

    Each is refined by probing (:func:`descend`), so the reported pair deploys and none of its
    lower lattice neighbours does. The square below the min-max level is then covered by cells
    of at most level / certify (split further where needed) and the certificate states the
    coverage and the samples below the level, none of which deploys.
    """
    probes = 0
    notes: list[str] = []
    while True:
        best, n = descend(fmap, _minmax_key, max_probes)
        probes += n
        if best is None:
            return Minima(None, None, None, None, probes, notes)
        level = max(best) * fmap.unit
        spacing = max(fmap.unit, min(fmap.coarse * fmap.unit, level / fmap.settings.certify))
        if fmap.cell_size_below(level) > spacing * (1 + 1e-9) and \
                fmap.split_below(level, spacing):
            continue
        break
    if n >= max_probes:
        notes.append(f"probe limit ({max_probes}) reached: the minimum may be coarser than "
                     "the lattice unit")
    cert = _certificate(fmap, level)
    best_sum, n = descend(fmap, _sum_key, max_probes)
    probes += n
    best = _best(fmap, _minmax_key)
    for _ in range(max_probes):   # the raster's choice must be a sampled pair that deploys
        runs = _all_runs(fmap)
        robust = _robust(fmap, runs, max(best) * (1 + robust_within))
        if robust is None or fmap.state[robust] == DEPLOYS:
            break
        fmap.sample([robust])
        fmap.settle()
        probes += 1
    else:
        robust = best
    return Minima(best, best_sum, cert, robust, probes, notes)


def _minmax_key(i, j):
    return (np.maximum(i, j), i + j)


def _sum_key(i, j):
    return (i + j, np.maximum(i, j))


def _best(fmap: FeasibilityMap, key) -> tuple[int, int] | None:
    ok = np.argwhere(fmap.state == DEPLOYS)
    if len(ok) == 0:
        return None
    k1, k2 = key(ok[:, 0], ok[:, 1])
    b = np.lexsort((k2, k1))[0]
    return int(ok[b, 0]), int(ok[b, 1])


def descend(fmap: FeasibilityMap, key, max_probes: int = 200, per_round: int = 8):
    """The deploying sample that minimises ``key`` after local probing.

    Each round samples, as one batch, up to ``per_round`` unknown lattice points within one
    ``topology`` cell of the current best that have a smaller key and that the raster (the
    map's interpolation of its samples) takes to deploy, spread over their range of keys; when
    there is none, the unknown lower neighbours of the best. A probe that deploys becomes the
    best and the map settles again; the search ends when no candidate is left, so the best's
    lower neighbours have all been run. Returns (best or None, probes).
    """
    n = 0
    while True:
        best = _best(fmap, key)
        if best is None or n >= max_probes:
            return best, n
        cand = _candidates(fmap, best, key, per_round)
        if not cand:
            return best, n
        n += fmap.sample(cand)
        fmap.settle()


def _candidates(fmap: FeasibilityMap, best, key, k: int) -> list[tuple[int, int]]:
    i, j = best
    w = fmap.top
    lo_i, lo_j = max(0, i - w), max(0, j - w)
    hi_i, hi_j = min(fmap.n, i + w + 1), min(fmap.n, j + w + 1)
    ii, jj = np.meshgrid(np.arange(lo_i, hi_i), np.arange(lo_j, hi_j), indexing="ij")
    unknown = fmap.state[lo_i:hi_i, lo_j:hi_j] == UNKNOWN
    k1, k2 = key(ii, jj)
    h1, h2 = key(i, j)
    better = unknown & ((k1 < h1) | ((k1 == h1) & (k2 < h2)))
    guess = better & fmap.raster()[lo_i:hi_i, lo_j:hi_j]
    near = better & (np.abs(ii - i) <= 1) & (np.abs(jj - j) <= 1)
    for mask in (guess, near):
        if mask.any():
            sel = np.flatnonzero(mask)
            sel = sel[np.lexsort((k2.flat[sel], k1.flat[sel]))]
            pick = np.unique(np.linspace(0, len(sel) - 1, min(k, len(sel))).round().astype(int))
            return [(int(ii.flat[sel[p]]), int(jj.flat[sel[p]])) for p in pick]
    return []


def _certificate(fmap: FeasibilityMap, level: float) -> Certificate:
    T1, T2, ok, _ = fmap.samples()
    below = np.maximum(T1, T2) < level - 1e-9 * max(1.0, level)
    if np.any(ok & below):   # the minimum is read from these samples: this is a bug
        raise RuntimeError(f"a sample below the minimum {level:g} deploys: no certificate")
    return Certificate(level=level, samples_below=int(below.sum()),
                       spacing=max(fmap.cell_size_below(level), fmap.unit))


def _robust(fmap: FeasibilityMap, runs, level_cap: float) -> tuple[int, int] | None:
    """The deploying pair with max(T1, T2) <= level_cap (lattice units) whose smallest margin
    (falling or rising, either axis, from the raster) is largest."""
    r = fmap.raster()
    lv = int(math.floor(level_cap + 1e-9))
    sub = r[:lv + 1, :lv + 1]
    if not sub.any():
        return None
    m = np.minimum.reduce([x[:lv + 1, :lv + 1] for x in runs])
    m = np.where(sub, m, -1)
    k = np.unravel_index(int(np.argmax(m)), m.shape)
    return int(k[0]), int(k[1])
