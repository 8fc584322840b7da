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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m orchestrator.peers.panel",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--connect", metavar="HOST:PORT",
                    help="connect to foldwing on this loopback address (else stdin/stdout)")
    ap.add_argument("--n-chord", type=int, default=0, help="panels along the chord (0: default)")
    ap.add_argument("--n-span", type=int, default=0, help="panels along the span (0: default)")
    ap.add_argument("--cd90", type=float, default=None, help="face-on normal-force coefficient")
    args = ap.parse_args(argv)
    options = {"n_chord": args.n_chord, "n_span": args.n_span, "cd90": args.cd90}
    channel, keep = channel_from_args(args.connect)
    serve(channel, panel_solver(options), "orchestrator.peers.panel")
    del keep
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
