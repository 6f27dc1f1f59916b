"""Bounds the command line checks options against and the application layer checks its API callers
against: one number each, in a module that imports nothing (the command line reads it at start-up)."""

# The most worker processes a local Dask cluster may have (--workers of batch and bench accuracy).
MAX_WORKERS = 1024
