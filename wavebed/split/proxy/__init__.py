"""The netem proxy node: admission, inbox, and the forwarding loops
(docs/ARCHITECTURE.md "Blocks and nodes")."""
