"""Scoring's faster paths give the metrics of the plain ones: the surface sampler draws trimesh's
points bit for bit (in face order), and the mesh scored on its own thread gives the metrics of a single-threaded score."""

import dataclasses

import numpy as np
import pytest
import trimesh

from scenes import generate
from scenes.spec import preset
from sensors.camera import camera
from sg_pipeline.build import BuildConfig, build
from simharness.evaluation import scoring
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig


@pytest.mark.parametrize("mesh", [trimesh.creation.box((1.0, 2.0, 0.5)), trimesh.creation.icosphere(2, 0.3),
                                  trimesh.creation.cylinder(0.2, 1.5, sections=17),
                                  trimesh.creation.icosphere(6, 1.5)], ids=["box", "sphere", "cylinder", "many-chunks"])
def test_surface_samples_are_trimesh_samples_bit_for_bit(mesh):
    mesh.apply_translation([3.0, -1.0, 0.7])
    got = scoring._sample(mesh, 4000.0)
    n = int(np.clip(mesh.area * 4000.0, 100, 2_000_000))
    want, _ = trimesh.sample.sample_surface(mesh, n, seed=0)
    assert got.shape == (n, 3) and got.dtype == np.float64
    # The same points in another order (by face), which scoring's distances do not see.
    def rows(p):
        return p[np.lexsort(p.T[::-1])]
    assert np.array_equal(rows(got), rows(want))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("score-threads")
    scene = generate(preset("tiny", seed=2))
    render_dataset(scene, root / "ds", camera("femto-bolt", (64, 48)), RenderConfig(robot=RobotConfig(fps=0.5)))
    build(root / "ds", root / "graph", BuildConfig(segmenter="gt"))
    return scene, root


def test_a_score_on_one_thread_and_on_two_are_the_same_metrics(tiny_run):
    scene, root = tiny_run
    two = scoring.score(scene, root / "graph" / "graph.json", root / "ds", threads=2)
    one = scoring.score(scene, root / "graph" / "graph.json", root / "ds", threads=1)
    assert two["mesh"]["accuracy"] > 0.5 and two["mesh"]["completeness"] > 0.5 and two["objects"]["nodes"] > 0
    assert one == two
    for bad in (0, 1.5, True):
        with pytest.raises(scoring.UsageError, match=f"score threads = {bad!r}: must be an integer >= 1"):
            scoring.score(scene, root / "graph" / "graph.json", root / "ds", threads=bad)


def test_truth_made_beforehand_on_its_thread_gives_the_same_metrics(tiny_run):
    scene, root = tiny_run
    plain = scoring.score(scene, root / "graph" / "graph.json", root / "ds")
    truth = scoring.Truth(scene, background=True)
    assert scoring.score(scene, root / "graph" / "graph.json", root / "ds", truth=truth) == plain
    assert set(truth._objects) == {o.id for o in scene.objects} and truth._surface is not None
    other = generate(preset("tiny", seed=3))
    with pytest.raises(scoring.HarnessError, match="truth was made for another scene or ScoreConfig"):
        scoring.score(scene, root / "graph" / "graph.json", root / "ds", truth=scoring.Truth(other))


def test_a_scene_scored_again_reuses_its_truth_and_any_change_makes_a_new_one(tiny_run):
    scene, root = tiny_run
    kept = scoring.Truth.of(scene)
    same = dataclasses.replace(scene)  # another Scene of the same content, as read back from its files
    assert scoring.Truth.of(same) is kept and kept.digest == scoring.scene_digest(same)
    assert scoring.score(same, root / "graph" / "graph.json", root / "ds", truth=kept)["objects"]["nodes"] > 0
    first = scene.objects[0]
    pose = np.array(first.T_world_object, np.float64)
    pose[0, 3] += 1e-12
    moved = dataclasses.replace(first, T_world_object=pose)
    mesh = scene.object_meshes[first.id].copy()
    mesh.vertices[0] += 1e-9
    variants = {"pose": dataclasses.replace(scene, objects=[moved, *scene.objects[1:]]),
                "object mesh": dataclasses.replace(scene, object_meshes={**scene.object_meshes, first.id: mesh}),
                "structure order": dataclasses.replace(scene, structure_meshes=dict(
                    reversed(list(scene.structure_meshes.items()))))}
    for what, variant in variants.items():
        again = scoring.Truth.of(scene)  # the one handed out, were the change not in the digest
        assert scoring.Truth.of(variant) is not again, what
    assert scoring.Truth.of(scene, scoring.ScoreConfig(samples_per_m2=50.0)) is not scoring.Truth.of(scene)


def test_places_without_a_clearance_are_scored_on_those_with_one():
    # graph.json's clearance is optional (null or absent); a null once made score crash with a TypeError.
    from sg_pipeline.graph import Layer, SceneGraph

    scene = generate(preset("tiny", seed=2))
    g = SceneGraph()
    for i, c in enumerate((0.6, None, 0.4)):
        g.add_node(SceneGraph.node_id(Layer.PLACES, i), Layer.PLACES, "place", (1.0 + i, 1.0, 0.0), clearance=c,
                   floor=0)
    g.add_node(SceneGraph.node_id(Layer.PLACES, 3), Layer.PLACES, "place", (1.0, 2.0, 0.0), floor=0)
    out = scoring.score_places(scene, g)
    assert out["places"] == 4 and out["min_clearance"] == 0.4
    for i in (0, 2):
        g.g.nodes[SceneGraph.node_id(Layer.PLACES, i)]["clearance"] = None
    assert scoring.score_places(scene, g)["min_clearance"] is None
