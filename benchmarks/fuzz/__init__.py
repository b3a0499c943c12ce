"""Hostile-input benchmark (`python -m benchmarks.fuzz`): mutated inputs through the CLI."""
