"""The sim cell around the drivers: the paper's objects and user URDFs (objects), placement (cell),
the cameras and park pose (cameras), scripted runs (scripted, tipped), random objects
(random_objects), renders (show) and the emulated real cell (emulate). docs/sim-cell.md."""
