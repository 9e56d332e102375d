"""pybullet implementations of the driver interfaces (issue 3)."""
