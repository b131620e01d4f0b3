"""Benchmarks comparing i2sl's vectorised swarm world with peer simulators."""
