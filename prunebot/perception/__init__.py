"""Perception: segmentations, the 2D plant graph and potential pruning points."""
