"""Peer codes run on the same cases as Towline's own models (for benchmarks and validation).

Each peer is optional: its module imports the peer lazily and raises a clear error if the
peer is not installed (``pip install towline[peers]``).
"""
