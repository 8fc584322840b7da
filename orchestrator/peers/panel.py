"""Reference peer: the built-in panel solver served from another process.

    python -m orchestrator.peers.panel                        # transport: pipe (stdin/stdout)
    python -m orchestrator.peers.panel --connect 127.0.0.1:P  # transport: socket

The case arrives with ``initialize`` (the spec's data); the peer builds the same
:class:`~orchestrator.cosim.panel_backend.PanelBackend` an in-process ``backend: {kind: panel,
added_mass: false}`` run would (mesh from ``--n-chord`` / ``--n-span``, ``--cd90``), so the
coupled run through ``backend: {kind: external}`` equals the in-process run. Added mass stays
out: the external side's loads are all the fluid does.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from ..cosim.protocol import split_address
from ..io.build import backend_of
from ..io.spec import CaseSpec
from .serve import channel_from_args, serve


def panel_solver(options: dict) -> Callable[[dict], object]:
    """``build(case) -> PanelBackend`` with the mesh ``options`` (panel spec keys)."""

    def build(case: dict):
        data = dict(case)
        data["backend"] = {"kind": "panel", "added_mass": False, **options}
        return backend_of(CaseSpec.model_validate(data))

    return build


def _checked(parse, what: str):
    """An argparse type: ``parse(text)``, any error one usage line naming ``what``."""
    def convert(text: str):
        try:
            return parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{what}: {exc}") from None
    return convert


def _address(text: str) -> str:
    split_address(text)
    return text


def _count(most: int):
    def parse(text: str) -> int:
        n = int(text)
        if not 0 <= n <= most:   # the panel spec's ranges
            raise ValueError(f"must be in [0, {most}], got {n}")
        return n
    return parse


def _cd90(text: str) -> float:
    v = float(text)
    if not 0.0 < v <= 3.0:   # the panel spec's range; also refuses nan
        raise ValueError(f"must be in (0, 3], got {text}")
    return v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m orchestrator.peers.panel",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--connect", metavar="HOST:PORT", type=_checked(_address, "loopback address"),
                    help="connect to foldwing on this loopback address (else stdin/stdout)")
    ap.add_argument("--n-chord", type=_checked(_count(64), "panels"), default=0,
                    help="panels along the chord (0: default)")
    ap.add_argument("--n-span", type=_checked(_count(256), "panels"), default=0,
                    help="panels along the span (0: default)")
    ap.add_argument("--cd90", type=_checked(_cd90, "C_D90"), default=None,
                    help="face-on normal-force coefficient, in (0, 3]")
    args = ap.parse_args(argv)
    options = {"n_chord": args.n_chord, "n_span": args.n_span, "cd90": args.cd90}
    channel, keep = channel_from_args(args.connect)
    serve(channel, panel_solver(options), "orchestrator.peers.panel")
    del keep
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
