"""The netem proxy node: admission, inbox, and the forwarding loops (DESIGN §3, §4)."""
