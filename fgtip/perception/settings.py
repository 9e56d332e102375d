"""Perception settings, SI units."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PerceptionSettings:
    # The region in {B} both cameras cover (scenes.cameras): objects must lie inside it.
    workspace_min: tuple[float, float, float] = (0.20, -0.35, -0.03)  # [m]
    workspace_max: tuple[float, float, float] = (0.85, 0.35, 0.70)
    edge_margin_m: float = 0.01  # an object this close to the workspace's side is partly out of view
    voxel_m: float = 0.004  # grid for the table and the clustering (the geometry uses every point)
    table_distance_m: float = 0.006  # RANSAC inlier distance (depth noise ~2-5 mm)
    table_iterations: int = 300
    table_sample: int = 40000  # points the plane is fitted on (a random subset: the plane has 3 numbers)
    above_table_m: float = 0.004  # points higher than this above the plane may belong to objects
    seed_height_m: float = 0.015  # objects are found from voxels this high (table noise stays below)
    grow_height_m: float = 0.012  # and grown down through voxels this high (~2.5 sigma of the overhead noise)
    cluster_voxel_m: float = 0.008  # the (coarser) grid DBSCAN runs on
    cluster_eps_m: float = 0.02  # DBSCAN neighbourhood on that grid
    cluster_min_points: int = 4
    join_strip_voxels: int = 30  # a cluster with this many voxels within eps of the object is part of it
    join_gap_m: float = 0.08  # and one this close to it across ground no camera sees
    expected_m: float = 0.03  # while it tips: clusters this close to where the object should be are it
    object_min_points: int = 60  # seed voxels (4 mm) needed for an object at all
    object_min_points_coarse: int = 15  # clusters on the DBSCAN grid smaller than this are noise
    band_low_m: float = 0.004  # the footprint band: this high above the table ...
    band_high_m: float = 0.025  # ... up to this (or half the object's height if lower)
    bin_m: float = 0.002  # boundary bins along the edge
    # a depth edge costs the overhead camera this many pixels of the face next to it: the one
    # its hole mask drops, and on average half a pixel to the next pixel centre (the sim's
    # D435 model, measured on the box's top edges at yaws 0-45 deg; calibrate a real camera
    # against a box of known size)
    edge_loss_px: float = 1.5
    base_plate_m: float = 0.06  # a level face lower than this is a base plate even if seen in part
    hidden_share_max: float = 0.5  # a far end hidden from above at more of its bins gives no width
    long_edge_m: float = 0.03  # a hull edge this long can be a pivot edge; else a round footprint
    contact_band_m: float = 0.0015  # boundary bins this close to the support line define the edge
    top_band_m: float = 0.008  # top-face points: within this of the top level
    top_normal_tolerance_deg: float = 10.0  # press candidates need the top's normal this close to +z
    press_spacing_m: float = 0.005
    press_edge_inset_m: float = 0.004  # press points keep this (plus the fingertip radius) from the edges
    fingertip_radius_m: float = 0.010
    push_height_m: float = 0.013  # push point above the table (all paper bases are >= 3 cm)
    levels_gap_m: float = 0.03  # two top levels this far apart in one cluster: two objects
