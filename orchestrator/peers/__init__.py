"""The solver side of the external-backend coupling (docs/coupling-protocol.md): the message
framing both sides share (:mod:`.protocol`), a generic serving loop (:mod:`.serve`), the
reference peer serving the built-in panel solver (``python -m orchestrator.peers.panel``) and
a C adapter template (``analytic_peer.c``)."""
