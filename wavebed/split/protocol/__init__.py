"""The wire protocol of a split run (DESIGN §5): frames and blocks of samples, the seal,
the handshake, the run key and the rejection reasons. It imports nothing else of the
split runtime."""
