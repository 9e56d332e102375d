"""The bottom layer that every other package shares: errors, SO(3) and frames, IRB120 kinematics,
the physics and measurement models, trial records and their files, the sensor noise model, and the
data types and driver interfaces (docs/design.md, "Layers"). It imports nothing of the project's."""
