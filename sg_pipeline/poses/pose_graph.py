"""Pose-graph optimisation of one floor segment (Open3D, Levenberg-Marquardt with line processes).

Nodes are `T_world_camera`; between consecutive frames a wheel edge (always) and an RGB-D odometry
edge (where it passed its check), each with its own information matrix; loop closures are
uncertain edges, which the optimiser weighs by a line process and prunes when they disagree with
the rest (Choi et al. 2015), so a wrong closure that passed verification does not bend the map.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.loop_closure import LoopClosure
from sg_pipeline.poses.odometry import OdometryEdge
from sg_pipeline.poses.planar import information

#: Share of the line-process weight below which a loop closure is pruned (Open3D's default).
EDGE_PRUNE = 0.25


def chain(start: np.ndarray, edges: list[OdometryEdge]) -> np.ndarray:
    """(N, 4, 4) poses from `start` integrated along the edges (RGB-D motion where it has one, else
    the wheels'): the initial guess of the optimisation and the positions loop candidates are sought by."""
    poses = [start]
    for e in edges:
        T_ts = e.visual if e.visual is not None else e.wheel
        poses.append(poses[-1] @ np.linalg.inv(T_ts))
    return np.array(poses)


def optimise(initial: np.ndarray, edges: list[OdometryEdge], loops: list[LoopClosure],
             config: PosesConfig) -> tuple[np.ndarray, int]:
    """(N, 4, 4) optimised `T_world_camera` of one segment (its first pose held fixed) and the number
    of loop closures the optimiser kept."""
    reg = o3d.pipelines.registration
    graph = reg.PoseGraph()
    for T in initial:
        graph.nodes.append(reg.PoseGraphNode(T))
    visual_info = information(config.odom_sigma_m, config.odom_sigma_deg)
    for k, e in enumerate(edges):
        graph.edges.append(reg.PoseGraphEdge(k, k + 1, e.wheel, e.wheel_info, uncertain=False))
        if e.visual is not None:
            graph.edges.append(reg.PoseGraphEdge(k, k + 1, e.visual, visual_info, uncertain=False))
    for lc in loops:
        graph.edges.append(reg.PoseGraphEdge(lc.source, lc.target, lc.T_target_source, visual_info, uncertain=True))
    option = reg.GlobalOptimizationOption(max_correspondence_distance=2 * config.loop_voxel_m,
                                          edge_prune_threshold=EDGE_PRUNE, preference_loop_closure=1.0,
                                          reference_node=0)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        reg.global_optimization(graph, reg.GlobalOptimizationLevenbergMarquardt(),
                                reg.GlobalOptimizationConvergenceCriteria(), option)
    kept = sum(1 for e in graph.edges if e.uncertain)
    return np.array([np.asarray(n.pose) for n in graph.nodes]), kept
