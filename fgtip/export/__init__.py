"""Sim-ready assets of a measured object (python -m fgtip.export): URDF, MJCF and USD with the
posterior's mass, CoM and friction, and draws from the posterior for domain randomisation."""
