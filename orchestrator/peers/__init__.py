"""The solver side of the external-backend coupling (docs/coupling-protocol.md): a generic
serving loop (:mod:`.serve`) over the message framing both sides share
(:mod:`orchestrator.cosim.protocol`), the reference peer serving the built-in panel solver
(``python -m orchestrator.peers.panel``) and a C adapter template (``analytic_peer.c``)."""
