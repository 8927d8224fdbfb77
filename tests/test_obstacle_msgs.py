"""/obstacles MarkerArray <-> ObstacleSet (boom_ros.obstacle_msgs)."""
import json
import math

import numpy as np
import pytest
from boom_core.world.distances import point_distances
from boom_core.world.obstacle_groups import building, power_line, tree
from boom_core.world.obstacles import Box, Cylinder, ObstacleSet, Plane, Pose, Sphere
from boom_ros.obstacle_msgs import (
    PLANE_THICKNESS,
    ObstacleMsgError,
    apply_marker_array,
    obstacle_to_marker,
    obstacles_from_marker_array,
    obstacles_to_marker_array,
)
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from scipy.spatial.transform import Rotation
from visualization_msgs.msg import Marker, MarkerArray

STAMP = Time(sec=12, nanosec=500)


@pytest.fixture
def rng():
    return np.random.default_rng(5)


def _pose(rng):
    return Pose(rng.uniform(-10, 10, 3), Rotation.random(random_state=rng).as_matrix())


def _world(rng) -> ObstacleSet:
    """Every primitive type, groups empty and named, with and without velocity."""
    obs = [
        Sphere(id=1, pose=_pose(rng), radius=0.7),
        Sphere(id=2, pose=_pose(rng), radius=1.3, group='balloons', velocity=rng.standard_normal(3)),
        Box(id=3, pose=_pose(rng), size=rng.uniform(0.1, 4, 3)),
        Cylinder(id=4, pose=_pose(rng), radius=0.25, height=3.5, group='poles', velocity=[0.1, 0, -0.2]),
        Plane(id=5, pose=_pose(rng)),
        Plane(id=6, pose=_pose(rng), group='ground'),
        *tree(10, [3, 4, 0], 0.3, 4.0, 2.0),
        *building(20, [-8, 2, 0], [10, 8, 12], yaw=0.3),
        power_line(30, [0, -5, 6], [20, -5, 7], 0.02),
    ]
    return ObstacleSet(obs)


def assert_same_obstacle(a, b):
    assert (type(a), a.id, a.group) == (type(b), b.id, b.group)
    np.testing.assert_allclose(a.pose.position, b.pose.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.pose.rotation, b.pose.rotation, rtol=0, atol=1e-12)
    for name in ('radius', 'height', 'size'):
        if hasattr(a, name):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-15)
    if a.velocity is None:
        assert b.velocity is None
    else:
        np.testing.assert_array_equal(a.velocity, b.velocity)


def assert_same_set(a: ObstacleSet, b: ObstacleSet):
    assert a.ids == b.ids
    for x, y in zip(a, b):
        assert_same_obstacle(x, y)


def _wire(arr: MarkerArray) -> MarkerArray:
    return deserialize_message(serialize_message(arr), MarkerArray)


def test_every_primitive_type_and_group_round_trips_through_serialisation(rng):
    world = _world(rng)
    arr = _wire(obstacles_to_marker_array(world, STAMP))
    back, errors = obstacles_from_marker_array(arr)
    assert errors == []
    assert_same_set(world, back)
    assert {k for k in ('sphere', 'box', 'cylinder', 'plane')} == {ob.kind for ob in back}
    # and markers -> obstacles -> markers reproduces the scales and poses
    again = obstacles_to_marker_array(back, STAMP)
    for m, n in zip(arr.markers, again.markers):
        assert (m.ns, m.id, m.type, m.action, m.text) == (n.ns, n.id, n.type, n.action, n.text)
        np.testing.assert_allclose([m.scale.x, m.scale.y, m.scale.z], [n.scale.x, n.scale.y, n.scale.z],
                                   rtol=1e-15)
        np.testing.assert_allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z],
                                   [n.pose.position.x, n.pose.position.y, n.pose.position.z], atol=1e-12)


def test_array_starts_with_deleteall_and_namespaces_are_groups_or_plane():
    world = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 1]), radius=1, group='tree'),
                         Plane(id=2, pose=Pose([0, 0, 0])),
                         Plane(id=3, pose=Pose([0, 0, 5]), group='roof'),
                         Box(id=4, pose=Pose([0, 0, 0]), size=[1, 2, 3])])
    arr = obstacles_to_marker_array(world, STAMP)
    assert arr.markers[0].action == Marker.DELETEALL
    assert [(m.ns, m.id) for m in arr.markers[1:]] == [('tree', 1), ('plane', 2), ('plane/roof', 3), ('', 4)]
    assert all(m.header.frame_id == 'world' and m.header.stamp == STAMP for m in arr.markers)
    assert len(obstacles_to_marker_array(world, STAMP, deleteall_first=False).markers) == 4


def test_hand_written_markers_decode_to_the_described_geometry():
    """Independent of the encoder: the marker fields as documented -> expected primitives."""
    q_x90 = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # 90 deg about x: local z -> world -y
    sphere = _marker(Marker.SPHERE, 'a', 1, (1, 2, 3), scale=(3, 3, 3))
    cyl = _marker(Marker.CYLINDER, 'b', 2, (0, 0, 1), q_x90, scale=(0.5, 0.5, 4))
    cube = _marker(Marker.CUBE, 'c', 3, (0, 0, 0), scale=(1, 2, 3))
    slab = _marker(Marker.CUBE, 'plane/ground', 4, (0, 0, -0.5), scale=(10, 10, 1.0))
    obs, errors = obstacles_from_marker_array(MarkerArray(markers=[sphere, cyl, cube, slab]))
    assert errors == []
    s, c, b, p = (obs.get(i) for i in (1, 2, 3, 4))
    assert isinstance(s, Sphere) and s.radius == 1.5 and s.group == 'a'
    assert isinstance(c, Cylinder) and (c.radius, c.height) == (0.25, 4.0)
    np.testing.assert_allclose(c.pose.rotation[:, 2], [0, -1, 0], atol=1e-12)
    # the cylinder's end cap centre is 2 m along -y: distance 0 there, 1 m beyond it
    d, _ = point_distances(np.array([[0, -2.0, 1], [0, -3.0, 1]]), [c])
    np.testing.assert_allclose(d[:, 0], [0.0, 1.0], atol=1e-12)
    assert isinstance(b, Box) and b.size.tolist() == [1, 2, 3]
    assert isinstance(p, Plane) and p.group == 'ground'
    d, _ = point_distances(np.array([[5.0, -7.0, 0.0], [0, 0, 2.0], [0, 0, -1.0]]), [p])
    np.testing.assert_allclose(d[:, 0], [0.0, 2.0, -1.0], atol=1e-12)  # top face z = 0 is the surface


def test_plane_marker_is_a_slab_below_the_surface_whose_top_face_is_the_plane(rng):
    p = Plane(id=7, pose=_pose(rng))
    m = obstacle_to_marker(p, STAMP)
    assert m.type == Marker.CUBE and m.ns == 'plane' and m.scale.z == PLANE_THICKNESS
    centre = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
    top = centre + 0.5 * m.scale.z * p.normal
    d, _ = point_distances(np.array([centre, top]), [p])
    np.testing.assert_allclose(d[:, 0], [-0.5 * PLANE_THICKNESS, 0.0], atol=1e-12)


def test_velocity_is_carried_in_text_json_and_absent_means_none():
    m = obstacle_to_marker(Sphere(id=1, pose=Pose([0, 0, 0]), radius=1, velocity=[0.1, -0.2, 1 / 3]), STAMP)
    assert json.loads(m.text) == {'velocity': [0.1, -0.2, 1 / 3]}
    ob = obstacles_from_marker_array(MarkerArray(markers=[m]))[0].get(1)
    assert ob.velocity.tolist() == [0.1, -0.2, 1 / 3]
    m.text = ''
    assert obstacles_from_marker_array(MarkerArray(markers=[m]))[0].get(1).velocity is None
    m.text = '{"note": "no velocity key"}'
    assert obstacles_from_marker_array(MarkerArray(markers=[m]))[0].get(1).velocity is None


def _marker(mtype, ns, mid, position=(0, 0, 0), quaternion=(0, 0, 0, 1), scale=(1, 1, 1),
            action=Marker.ADD, frame_id='world'):
    m = Marker(type=mtype, ns=ns, id=mid, action=action)
    m.header.frame_id = frame_id
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in position)
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in scale)
    return m


def _delete(ns, mid):
    return Marker(ns=ns, id=mid, action=Marker.DELETE)


def test_add_is_modify_delete_by_ns_and_id_or_id_alone_and_input_set_is_untouched():
    base = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 0]), radius=1, group='g'),
                        Box(id=2, pose=Pose([1, 0, 0]), size=[1, 1, 1], group='h'),
                        Plane(id=3, pose=Pose([0, 0, 0]), group='ground')])
    moved = _marker(Marker.SPHERE, 'g', 1, (5, 0, 0), scale=(4, 4, 4))
    new = _marker(Marker.CYLINDER, 'k', 9, scale=(1, 1, 2))
    out, errors = apply_marker_array(base, MarkerArray(markers=[moved, new, _delete('h', 2)]))
    assert errors == []
    assert out.ids == (1, 3, 9)
    assert out.get(1).pose.position.tolist() == [5, 0, 0] and out.get(1).radius == 2.0
    assert base.ids == (1, 2, 3) and base.get(1).radius == 1.0  # not modified
    out, errors = apply_marker_array(base, MarkerArray(markers=[_delete('', 2), _delete('plane/ground', 3)]))
    assert errors == [] and out.ids == (1,)


def test_delete_with_wrong_namespace_or_unknown_id_is_reported_and_changes_nothing():
    base = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 0]), radius=1, group='g')])
    out, errors = apply_marker_array(base, MarkerArray(markers=[_delete('other', 1), _delete('g', 7)]))
    assert out.ids == (1,)
    assert len(errors) == 2
    assert "ns='other' id=1" in errors[0] and "ns 'g'" in errors[0]
    assert "ns='g' id=7" in errors[1] and 'no such id' in errors[1]


def test_deleteall_clears_every_namespace_and_later_markers_in_the_array_apply():
    base = ObstacleSet([Sphere(id=1, pose=Pose([0, 0, 0]), radius=1, group='g'),
                        Plane(id=2, pose=Pose([0, 0, 0]))])
    after = _marker(Marker.SPHERE, 'x', 5, scale=(2, 2, 2))
    before = _marker(Marker.SPHERE, 'x', 4, scale=(2, 2, 2))
    out, errors = apply_marker_array(base, MarkerArray(markers=[before, Marker(action=Marker.DELETEALL), after]))
    assert errors == [] and out.ids == (5,)
    # incremental: an array without DELETEALL keeps what was there
    out, _ = apply_marker_array(out, MarkerArray(markers=[before]))
    assert out.ids == (5, 4)


BAD_MARKERS = [
    ('pose.position', {'position': (0, math.nan, 0)}),
    ('pose.orientation', {'quaternion': (0, 0, 0, math.inf)}),
    ('scale must be finite', {'scale': (1, math.nan, 1)}),
    ('scale.y must be > 0', {'scale': (1, 0, 1)}),
    ('scale.z must be > 0', {'scale': (1, 1, -2)}),
    ('unit quaternion', {'quaternion': (0, 0, 0, 1.01)}),
    ('unit quaternion', {'quaternion': (0, 0, 0, 0)}),
    ("frame_id must be 'world'", {'frame_id': 'map'}),
]


@pytest.mark.parametrize('mtype', [Marker.SPHERE, Marker.CUBE, Marker.CYLINDER])
@pytest.mark.parametrize('expected, kwargs', BAD_MARKERS)
def test_invalid_marker_is_rejected_by_name_and_the_rest_of_the_array_is_kept(mtype, expected, kwargs):
    good = _marker(Marker.SPHERE, 'ok', 1, scale=(2, 2, 2))
    bad = _marker(mtype, 'bad', 2, **kwargs)
    out, errors = obstacles_from_marker_array(MarkerArray(markers=[good, bad]))
    assert out.ids == (1,)
    assert len(errors) == 1 and errors[0].startswith("marker ns='bad' id=2: ") and expected in errors[0]


@pytest.mark.parametrize('expected, marker', [
    ('SPHERE scale must be uniform', _marker(Marker.SPHERE, 'n', 3, scale=(1, 1, 1.1))),
    ('CYLINDER scale.x and scale.y must be equal', _marker(Marker.CYLINDER, 'n', 3, scale=(1, 2, 3))),
    ('type 0 (ARROW) is not an obstacle type', _marker(Marker.ARROW, 'n', 3)),
    ('type 99 (unknown)', _marker(99, 'n', 3)),
    ('unknown action 1', _marker(Marker.SPHERE, 'n', 3, action=1)),
    ('text must be empty or a JSON object', _marker(Marker.SPHERE, 'n', 3)),
    ('text velocity must be 3 finite numbers', _marker(Marker.SPHERE, 'n', 3)),
])
def test_shape_type_action_and_text_errors_name_the_marker(expected, marker):
    if expected.startswith('text must'):
        marker.text = 'moving fast'
    elif expected.startswith('text velocity'):
        marker.text = '{"velocity": [1, 2]}'
    out, errors = obstacles_from_marker_array(MarkerArray(markers=[marker]))
    assert len(out) == 0
    assert len(errors) == 1 and errors[0].startswith("marker ns='n' id=3: ") and expected in errors[0]


def test_empty_frame_id_is_read_as_world_and_slightly_unnormalised_quaternion_is_accepted():
    m = _marker(Marker.SPHERE, 'n', 3, quaternion=(0, 0, 0, 1.0005), scale=(2, 2, 2), frame_id='')
    out, errors = obstacles_from_marker_array(MarkerArray(markers=[m]))
    assert errors == [] and out.ids == (3,)
    np.testing.assert_allclose(out.get(3).pose.rotation, np.eye(3), atol=1e-15)


def test_box_in_a_plane_namespace_group_is_refused_on_encoding():
    with pytest.raises(ObstacleMsgError, match=r"obstacle id 4 \(box\): group 'plane/x' is reserved"):
        obstacles_to_marker_array([Box(id=4, pose=Pose([0, 0, 0]), size=[1, 1, 1], group='plane/x')], STAMP)


def test_coalesced_arrays_apply_like_the_sequence_with_fewer_markers(rng):
    """Random sequences of valid ADD / DELETE / DELETEALL over a few ids: one coalesced array gives the
    obstacle set (and errors) of applying every array in order; repeated ADDs of an id collapse."""
    from boom_ros.obstacle_msgs import coalesce_marker_arrays
    for _ in range(200):
        msgs, present = [], set()
        for _ in range(int(rng.integers(1, 6))):
            markers = []
            for _ in range(int(rng.integers(1, 5))):
                i = int(rng.integers(1, 4))
                kind = rng.random()
                if kind < 0.1:
                    markers.append(Marker(action=Marker.DELETEALL))
                    present = set()
                elif kind < 0.3 and i in present:
                    markers.append(_delete('g', i))
                    present.discard(i)
                else:
                    markers.append(_marker(Marker.SPHERE, 'g', i, tuple(rng.uniform(-5, 5, 3)), scale=(1, 1, 1)))
                    present.add(i)
            msgs.append(MarkerArray(markers=markers))
        seq, seq_errors = ObstacleSet(), []
        for m in msgs:
            seq, e = apply_marker_array(seq, m)
            seq_errors += e
        merged = coalesce_marker_arrays(msgs)
        out, errors = apply_marker_array(ObstacleSet(), merged)
        assert errors == seq_errors == []
        assert sorted(out.ids) == sorted(seq.ids)      # the same set (insertion order may differ)
        for i in out.ids:
            assert out.get(i).pose.position.tolist() == seq.get(i).pose.position.tolist()
        assert len(merged.markers) <= sum(len(m.markers) for m in msgs)
    burst = [MarkerArray(markers=[_marker(Marker.SPHERE, 'g', 1, (k, 0, 0))]) for k in range(1000)]
    (only,) = coalesce_marker_arrays(burst).markers
    assert only.pose.position.x == 999


def test_a_complete_array_supersedes_the_queue_whatever_the_padding_of_its_first_marker():
    """ObstacleQueue: an array whose first marker is a DELETEALL replaces what is queued, for frame
    ids and namespaces of every length modulo 4 (the CDR padding); any other first action queues."""
    from boom_ros.obstacle_msgs import ObstacleQueue
    before = serialize_message(MarkerArray(markers=[_marker(Marker.SPHERE, 'g', 1, (0, 0, 0))]))
    for frame in ('', 'w', 'wo', 'world', 'worl'):
        for ns in ('', 'g', 'gr', 'grp', 'obstacles'):
            for action in (Marker.ADD, Marker.DELETE, Marker.DELETEALL):
                first = Marker(action=action, ns=ns, id=7, type=Marker.SPHERE)
                first.header.frame_id = frame
                q = ObstacleQueue(16)
                q.push(before)
                q.push(serialize_message(MarkerArray(markers=[first, _marker(Marker.SPHERE, 'g', 1, (0, 0, 0))])))
                assert len(q.take()) == (1 if action == Marker.DELETEALL else 2), (frame, ns, action)
                assert len(q) == 0
    q = ObstacleQueue(16)
    for data in (before, serialize_message(MarkerArray())):           # an empty array supersedes nothing
        q.push(data)
    assert len(q.take()) == 2


def test_the_queue_applies_like_every_array_in_order_and_refuses_a_malformed_one_without_losing_the_rest(rng):
    """Random sequences of complete (DELETEALL first) and incremental arrays: applying what
    ObstacleQueue.take gives equals applying all of them in order, and a burst of complete sets
    gives one. A truncated array that starts with a DELETEALL supersedes nothing: it is refused
    (an ObstacleMsgError in its place) and the valid arrays before it still apply. Beyond ``depth``
    incremental arrays the oldest is dropped and counted."""
    from boom_ros.obstacle_msgs import ObstacleMsgError, ObstacleQueue
    for _ in range(100):
        msgs = []
        for _ in range(int(rng.integers(1, 8))):
            markers = [Marker(action=Marker.DELETEALL)] if rng.random() < 0.4 else []
            for _ in range(int(rng.integers(0, 3))):
                markers.append(_marker(Marker.SPHERE, 'g', int(rng.integers(1, 4)), tuple(rng.uniform(-5, 5, 3)),
                                       scale=(1, 1, 1)))
            msgs.append(MarkerArray(markers=markers))
        q = ObstacleQueue(16)
        for m in msgs:
            q.push(serialize_message(m))
        kept = q.take()
        assert len(q) == 0 and 1 <= len(kept) <= len(msgs)
        full, part = ObstacleSet(), ObstacleSet()
        for m in msgs:
            full, _ = apply_marker_array(full, m)
        for m in kept:
            part, _ = apply_marker_array(part, m)
        assert sorted(full.ids) == sorted(part.ids)
        for i in full.ids:
            assert full.get(i).pose.position.tolist() == part.get(i).pose.position.tolist()
    complete = serialize_message(MarkerArray(markers=[Marker(action=Marker.DELETEALL)]))
    q = ObstacleQueue(16)
    for _ in range(1000):
        q.push(complete)
    assert len(q.take()) == 1 and q.dropped == 0
    good = serialize_message(MarkerArray(markers=[_marker(Marker.SPHERE, 'g', 1, (1, 2, 3), scale=(1, 1, 1))]))
    bad = serialize_message(MarkerArray(markers=[Marker(action=Marker.DELETEALL),
                                                 _marker(Marker.SPHERE, 'g', 2, (0, 0, 0))]))[:60]
    q.push(good)
    q.push(bad)
    first, second = q.take()
    assert isinstance(second, ObstacleMsgError) and apply_marker_array(ObstacleSet(), first)[0].ids == (1,)
    q = ObstacleQueue(3)
    for _ in range(5):
        q.push(good)
    assert len(q) == 3 and q.dropped == 2
    q = ObstacleQueue(2)
    for data in (good, complete, good):       # the first is dropped, but a later complete set supersedes it
        q.push(data)
    assert q.dropped == 0 and len(q.take()) == 2


def test_a_complete_set_republished_with_new_stamps_has_the_same_key_and_any_content_change_another():
    """complete_set_key: the same set at another stamp -> equal keys; a moved, resized or re-grouped
    obstacle, or a velocity text -> another key; incremental arrays and rclpy messages -> None."""
    from boom_core.world.obstacles import Pose, Sphere
    from boom_ros.marker_cdr import read_marker_array
    from boom_ros.obstacle_msgs import complete_set_key, obstacles_to_marker_array
    from builtin_interfaces.msg import Time

    def key(obstacles, sec=1):
        return complete_set_key(read_marker_array(serialize_message(obstacles_to_marker_array(obstacles, Time(sec=sec)))))
    s = Sphere(id=1, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.0]))
    assert key([s]) is not None and key([s]) == key([s], sec=99)
    for other in (Sphere(id=1, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.001])),
                  Sphere(id=1, radius=0.31, pose=Pose.from_orientation([1.0, 2.0, 3.0])),
                  Sphere(id=1, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.0]), group='tree'),
                  Sphere(id=1, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.0]), velocity=[0.1, 0.0, 0.0]),
                  Sphere(id=2, radius=0.3, pose=Pose.from_orientation([1.0, 2.0, 3.0]))):
        assert key([other]) != key([s]), other
    incremental = serialize_message(MarkerArray(markers=[_marker(Marker.SPHERE, 'g', 1, (0, 0, 0))]))
    assert complete_set_key(read_marker_array(incremental)) is None
    assert complete_set_key(obstacles_to_marker_array([s], Time())) is None      # an rclpy message


def test_texts_that_break_json_or_float_are_rejected_markers_not_exceptions():
    """A marker text nested deeper than the interpreter's recursion limit (json.loads raises
    RecursionError) or a velocity integer beyond float64 (math.isfinite raises OverflowError) is a
    rejected marker with a bounded message; the rest of the array is applied."""
    for text in ('[' * 100_000, '{"velocity": [1' + '0' * 400 + ', 0, 0]}'):
        bad = _marker(Marker.SPHERE, 'g', 5, (0, 0, 0), scale=(1, 1, 1))
        bad.text = text
        good = _marker(Marker.SPHERE, 'g', 6, (1, 0, 0), scale=(1, 1, 1))
        out, errors = apply_marker_array(ObstacleSet(), MarkerArray(markers=[bad, good]))
        assert out.ids == (6,) and len(errors) == 1 and 'id=5' in errors[0] and len(errors[0]) < 300, errors
