"""The wire protocol of a split run (docs/ARCHITECTURE.md "Sessions and the wire"): frames and
blocks of samples, the seal, the handshake, the run key and the rejection reasons. It
imports nothing else of the split runtime."""
