"""Simulation: procedural vines, PyBullet scenes, rendering and synthetic datasets."""
