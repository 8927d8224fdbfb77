"""boom_tools.scene: the geometry the viewers draw (cylinders, primitives' orientation, the chunked TCP path)."""
import numpy as np
from boom_core.robot.kinematics import Kinematics
from boom_tools import scene
from boom_tools.scene import PATH_CHUNK, SceneBuilder, _x_onto, _z_onto, cylinder_pivots


def test_drawn_cylinders_have_the_model_length_at_random_configurations(model):
    kin = Kinematics(model)
    rng = np.random.default_rng(5)
    lk = model.linkages
    for q in rng.uniform(model.q_min, model.q_max, size=(30, 12)):
        kin.update(q)
        drawn = np.array([np.linalg.norm(b - a) for a, b in cylinder_pivots(kin)])
        np.testing.assert_allclose(drawn, lk.retracted_length + q[:5], atol=1e-9)   # L = L_r + s (law of cosines)


def test_primitive_rotations_turn_their_axis_onto_any_direction():
    rng = np.random.default_rng(2)
    for d in [*np.eye(3), *(-np.eye(3)), *rng.normal(size=(40, 3))]:
        d = d / np.linalg.norm(d)
        for rot, axis in ((_z_onto(d), [0, 0, 1]), (_x_onto(d), [1, 0, 0])):
            np.testing.assert_allclose(rot @ axis, d, atol=1e-12)
            np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
            assert np.isclose(np.linalg.det(rot), 1.0)


def test_the_incremental_tcp_path_chunks_add_up_to_the_full_path(model, monkeypatch):
    sent, lines = {}, []
    monkeypatch.setattr(scene, 'line_entity', lambda eid, pts, *a: lines.append((eid, np.array(pts))) or eid)
    b = SceneBuilder(model)
    rng = np.random.default_rng(4)
    for i, q in enumerate(rng.uniform(model.q_min, model.q_max, size=(3 * PATH_CHUNK + 37, 12))):
        b.set_configuration(q)
        if i % 7 == 0:
            lines.clear()
            b.path_entities(0, full=False)
            sent.update(dict(lines))
    lines.clear()
    b.path_entities(0, full=False)
    sent.update(dict(lines))
    lines.clear()
    b.path_entities(0, full=True)
    full = dict(lines)
    assert sorted(sent) == sorted(full) and len(full) == (len(b.path) - 2) // PATH_CHUNK + 1
    for k in full:
        np.testing.assert_array_equal(sent[k], full[k])
    joined = np.concatenate([full[f'tcp_path/{k}'][(k > 0):] for k in range(len(full))])
    np.testing.assert_array_equal(joined, np.array(b.path))
