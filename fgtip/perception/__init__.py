"""Perception: from the cell's depth clouds to the object's geometry before contact (pivot edge,
footprint width, top face, push point, press candidates, a planar CoM prior) and its tilt while
it tips. open3d does the cloud work (voxel grid, RANSAC plane, DBSCAN); the geometry on the
object's own points is small numpy."""
