"""The controller side: controllers (3) and (24) and the controller wave end."""
