"""The Arduino serial backend: protocol, host transport, emulated boards, firmware."""
