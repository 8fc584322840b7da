"""The cases of an uncertainty study: every sample of the uncertain inputs applied to every
case of the spec (each case of its sweep, if it has one), each sample a case of its own.

The samples are the same for every base case (common random numbers: the modes compared at
one airspeed see the same geometries). With ``method: sobol`` the points are a Saltelli design
(:mod:`orchestrator.uq.sensitivity`), with ``lhs`` a Latin hypercube; both are seeded
(``scipy.stats.qmc``), so the same file gives the same cases, bit for bit, and the same
case_ids (which is what lets an interrupted run resume).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from ..errors import SpecError
from ..io.spec import (
    DEFAULT_MAX_CASES,
    CaseSpec,
    _as_json,
    _fmt_value,
    _plain,
    cases_of,
    format_validation_error,
    read_spec_file,
)
from ..io.uncertain import UncertainSpec
from .sensitivity import saltelli_design, saltelli_matrix


@dataclass(frozen=True)
class Design:
    """``paths`` the d uncertain inputs (dotted fields); ``unit`` (m, d) the points in the unit
    hypercube and ``values`` (m, d) the input values (SI) of the m samples; ``bases`` the spec's
    cases; ``cases[b][k]`` base ``b`` with sample ``k`` applied."""

    uncertain: UncertainSpec
    paths: tuple[str, ...]
    unit: np.ndarray
    values: np.ndarray
    bases: list[CaseSpec]
    cases: list[list[CaseSpec]]

    @property
    def all_cases(self) -> list[CaseSpec]:
        return [c for row in self.cases for c in row]


def unit_points(u: UncertainSpec) -> np.ndarray:
    """The (m, d) sample points in the open unit hypercube (seeded)."""
    from scipy.stats import qmc

    d = len(u.inputs)
    if u.method == "sobol":
        return saltelli_matrix(*saltelli_design(d, u.samples, u.seed))
    return qmc.LatinHypercube(d=d, seed=u.seed).random(u.samples)


def parse_uncertain(raw, source: str) -> UncertainSpec:
    """Validate the ``uncertain:`` mapping; SpecError with one line per problem."""
    if not isinstance(raw, dict):
        raise SpecError(f"{source}: uncertain: must be a mapping (inputs, samples, method, "
                        "seed)")
    try:
        _plain(raw, "uncertain")
        return UncertainSpec.model_validate_json(_as_json(raw), strict=True)
    except ValidationError as exc:
        tags = {"uniform", "normal", "truncnormal", "lognormal"}
        lines = []
        for line, err in zip(format_validation_error(exc), exc.errors()):
            loc = ".".join(str(p) for p in err["loc"] if p not in tags)
            lines.append(f"{source}: uncertain.{loc}: {line.split(': ', 1)[1]}")
        raise SpecError("\n".join(lines)) from None


def _field(dump: dict, path: str, source: str) -> float:
    """The current value of the numeric field at ``path``; SpecError naming it if there is no
    such field or it is not a number."""
    node = dump
    for i, k in enumerate(path.split(".")):
        here = ".".join(path.split(".")[:i + 1])
        if isinstance(node, list):
            if not (k.isdigit() and int(k) < len(node)):
                raise SpecError(f"{source}: uncertain.inputs.{path}: {here[:-len(k) - 1]} is a "
                                f"list of {len(node)}; index must be 0-{len(node) - 1}")
            node = node[int(k)]
        elif isinstance(node, dict) and k in node:
            node = node[k]
        else:
            keys = ", ".join(sorted(node)) if isinstance(node, dict) else ""
            raise SpecError(f"{source}: uncertain.inputs.{path}: no such field in the case"
                            + (f" ({here.rsplit('.', 1)[0] if '.' in here else '(top level)'} "
                               f"has {keys[:200]})" if keys else ""))
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise SpecError(f"{source}: uncertain.inputs.{path}: not a numeric field (it holds "
                        f"{_fmt_value(node)})")
    if isinstance(node, int):   # a validated case holds its real-valued fields as floats
        raise SpecError(f"{source}: uncertain.inputs.{path}: an integer field (it holds "
                        f"{node}); an uncertain input takes real values: sweep it instead")
    return float(node)


def sample_label(u: UncertainSpec, k: int) -> str:
    """The label of sample ``k``: ``u00012`` for a Latin hypercube; for a Saltelli design the
    block and the row, ``a00012`` (A), ``b00012`` (B), ``x2-00012`` (AB_3), so that the
    samples of a design keep their names, and their case_ids, when ``samples`` is doubled (the
    first N rows of a Sobol sequence do not change): a larger study reuses a smaller one."""
    if u.method != "sobol":
        return f"u{k:05d}"
    block, row = divmod(k, u.samples)
    tag = "a" if block == 0 else "b" if block == 1 else f"x{block - 2}-"
    return f"{tag}{row:05d}"


def sample_name(base: str, label: str) -> str:
    """``<base>-<label>``, cut and hashed to stay a valid name of at most 64 characters."""
    name = f"{base}-{label}"
    if len(name) <= 64:
        return name
    digest = hashlib.sha256(base.encode()).hexdigest()[:6]
    return f"{base[:63 - len(label) - 7]}{digest}-{label}"


def apply_sample(base: CaseSpec, u: UncertainSpec, values: np.ndarray, k: int) -> CaseSpec:
    """``base`` with the values of sample ``k`` (one per input, SI) set, named after the
    sample (:func:`sample_label`)."""
    edits = {"name": sample_name(base.name, sample_label(u, k))}
    for (path, dist), v in zip(u.inputs.items(), values):
        for p in (path, *dist.also):
            edits[p] = float(v)
    return base.replace(**edits)


def _refuse_swept(u: UncertainSpec, sweep, source: str) -> None:
    """SpecError naming an uncertain field that is also swept (or one inside the other): its
    samples would silently override the swept values."""
    if not isinstance(sweep, dict):
        return   # the sweep's own check refuses it
    swept = [(key, f"sweep.{key}") for key in sweep]
    for key, v in sweep.items():   # a linked axis's fields take its values too
        also = v.get("also") if isinstance(v, dict) else None
        swept += [(a, f"sweep.{key}.also: {a}") for a in also if isinstance(a, str)] \
            if isinstance(also, list) else []
    for path_, dist in u.inputs.items():
        for f in (path_, *dist.also):
            for key, where in swept:
                if isinstance(key, str) and (f == key or f.startswith(key + ".")
                                             or key.startswith(f + ".")):
                    raise SpecError(f"{source}: uncertain.inputs.{path_}: "
                                    + ("" if f == path_ else f"(also {f}) ")
                                    + f"is also swept ({where}); a field is either "
                                    "uncertain or swept, not both")


def with_samples(u: UncertainSpec, samples: int) -> UncertainSpec:
    """``u`` with ``samples`` base samples (``--samples``), checked as the spec's own field
    is (SpecError naming ``--samples``)."""
    try:
        return UncertainSpec.model_validate_json(
            _as_json({**u.model_dump(mode="json"), "samples": samples}), strict=True)
    except ValidationError as exc:
        first = format_validation_error(exc)[0]
        raise SpecError(f"--samples: {first.split(': ', 1)[-1]}") from None


def load_design(path: str | Path, max_cases: int = DEFAULT_MAX_CASES,
                samples: int | None = None) -> Design:
    """The uncertainty study of a spec file with an ``uncertain:`` section, every case
    validated (the support ends of every input first, so a range that leaves the field's
    allowed range is refused at once, naming the field). ``samples``: the base sample count
    instead of the file's ``uncertain.samples``. A ``limits:`` section beside it (for
    ``foldwing design``) is ignored here."""
    p = Path(path)
    data = read_spec_file(p)
    if "uncertain" not in data:
        raise SpecError(f"{p}: uncertain: required (the uncertain inputs and their sampling)")
    u = parse_uncertain(data.pop("uncertain"), str(p))
    if samples is not None:
        u = with_samples(u, samples)
    data.pop("limits", None)
    _refuse_swept(u, data.get("sweep"), str(p))
    bases = cases_of(data, p, max_cases)
    total = len(bases) * u.n_cases
    if total > max_cases:
        raise SpecError(f"{p}: uncertain: {len(bases)} cases x {u.n_cases} samples = {total} "
                        f"cases; must be <= {max_cases} (--max-cases)")
    dump = bases[0].model_dump(mode="json")
    for path_, dist in u.inputs.items():
        for f in (path_, *dist.also):
            _field(dump, f, str(p))
        for end in dist.support():  # the extremes the sampling can reach must be valid
            try:
                apply_sample(bases[0], u, np.array([end if q == path_ else _field(dump, q, "")
                                                    for q in u.inputs]), 0)
            except SpecError as exc:
                raise SpecError(f"{p}: uncertain.inputs.{path_}: the distribution reaches "
                                f"{end:.6g}, which the case refuses: "
                                f"{str(exc).splitlines()[0].split(': ', 1)[-1]}") from None
    unit = unit_points(u)
    values = np.column_stack([dist.ppf(unit[:, j]) for j, dist in enumerate(u.inputs.values())])
    cases = [[apply_sample(b, u, values[k], k) for k in range(len(values))] for b in bases]
    return Design(u, tuple(u.inputs), unit, values, bases, cases)
