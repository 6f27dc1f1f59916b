"""Measuring tools: metrics, accuracy sweeps and their report, stability catalogue, edge
visibility, contact sheets, timing and benchmarks (with their peers). May use the GPU side; never the apps."""
