"""Peer renderers for ``shade bench speed --peers``, each run as its own script (see bench_speed.py)."""
