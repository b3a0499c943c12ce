"""Plan validation: replay a cut plan in PyBullet against a scene, independent of the planner."""
