"""Issue 15, controller and world side: capsule closest points (checked against python-fcl), allowed
contacts (sensors, capsules, metrics), the protective stop and the path tolerances of the controller."""
import fcl
import numpy as np
import pytest

from boom_core.control.controller import Controller
from boom_core.control.params import ControllerParams
from boom_core.control.path_tolerance import PathTolerance
from boom_core.control.status import ControlStatus
from boom_core.geometry.orientation import exp_so3
from boom_core.plant.base import StuckActuator
from boom_core.robot.kinematics import Kinematics
from boom_core.simulation.lockstep import default_sim_setup, run_scenario
from boom_core.simulation.metrics import boom_clearance_series
from boom_core.simulation.runlog import RunLog
from boom_core.world.allowed_contacts import (
    GROUND_GROUP,
    AllowedContacts,
    allowed_contacts_from_config,
    default_allowed_contacts,
)
from boom_core.world.distances import (
    capsule_clearance,
    link_nearest,
    pack_obstacles,
    point_distances,
    segment_minima,
)
from boom_core.world.obstacle_groups import building, rotation_from_z_axis
from boom_core.world.obstacles import Box, Cylinder, ObstacleError, ObstacleSet, Plane, Pose, Sphere
from boom_core.world.proximity import ProximityFlag, ProximityWorld, fcl_geometry, no_obstacles
from boom_core.world.scenario import load_scenario

DT = 0.002


def _solids(rng):
    return [Sphere(id=1, radius=0.8, pose=Pose(np.array([3.0, 1.0, 2.0]))),
            Box(id=2, size=np.array([1.0, 2.0, 0.5]), pose=Pose(np.array([0.0, 3.0, 1.0]), exp_so3(rng.normal(size=3)))),
            Cylinder(id=3, radius=0.4, height=2.0, pose=Pose(np.array([-2.0, 0.0, 1.0]), exp_so3(rng.normal(size=3))))]


def _fcl_capsule_distance(a, b, radius, prim):
    cap = fcl.CollisionObject(fcl.Capsule(radius, float(np.linalg.norm(b - a))),
                              fcl.Transform(rotation_from_z_axis(b - a), 0.5 * (a + b)))
    obj = fcl.CollisionObject(fcl_geometry(prim), fcl.Transform(prim.pose.rotation, prim.pose.position))
    return fcl.distance(cap, obj, fcl.DistanceRequest(), fcl.DistanceResult())


def test_capsule_clearance_and_link_nearest_match_python_fcl():
    """Random capsules against a sphere, a rotated box and a rotated cylinder: the clearances of
    capsule_clearance (8 grid stages) and link_nearest (4 stages, the controller's) against fcl's
    capsule distance (outside; fcl has no signed distance), and the closest axis point is consistent:
    sd(point) - radius = clearance."""
    rng = np.random.default_rng(3)
    prims = _solids(rng)
    packed = pack_obstacles(prims)
    worst_fine = worst_coarse = 0.0
    compared = 0
    for _ in range(150):
        a = rng.uniform(-4.0, 4.0, 3)
        b = a + rng.normal(size=3) * 2.0
        r = float(rng.uniform(0.05, 0.4))
        seg = np.array([[a, b]])
        fine = capsule_clearance(seg, [r], packed).per_pair[0]
        for prim in prims:
            ref = _fcl_capsule_distance(a, b, r, prim)
            if ref <= 1e-3:
                continue
            col = int(np.flatnonzero(packed.ids == prim.id)[0])
            counts = np.zeros((1, packed.count), dtype=bool)
            counts[0, col] = True
            near = link_nearest(seg, [r], packed, 100.0, counts)
            worst_fine = max(worst_fine, abs(fine[col] - ref))
            worst_coarse = max(worst_coarse, abs(near.clearance[0] - ref))
            sd, _ = point_distances(near.point, [prim])
            assert sd[0, 0] - r == pytest.approx(near.clearance[0], abs=1e-9)
            compared += 1
    assert compared > 200
    assert worst_fine < 1e-4, worst_fine          # fcl's own tolerance is ~1e-5 here
    assert worst_coarse < 3e-3, worst_coarse


def test_sphere_and_plane_minima_are_the_closed_forms():
    """Sphere: the clipped projection of the centre; plane: the nearer endpoint -- equal to a dense
    sampling's minimum (the sampled minimum can only be larger)."""
    rng = np.random.default_rng(5)
    prims = [Sphere(id=1, radius=0.7, pose=Pose(np.array([0.5, -0.3, 0.2]))),
             Plane(id=2, pose=Pose(np.array([0.0, 0.0, -2.0]), rotation_from_z_axis([0.2, -0.1, 1.0])))]
    packed = pack_obstacles(prims)
    ts = np.linspace(0.0, 1.0, 20001)
    for _ in range(50):
        a, ab = rng.uniform(-3, 3, 3), rng.normal(size=3) * 3.0
        t, sd = segment_minima(np.array([a, a]), np.array([ab, ab]), packed, np.array([0, 1]))
        for j in range(2):
            dense = point_distances(a + ts[:, None] * ab, [prims[j]])[0][:, 0]
            assert sd[j] <= dense.min() + 1e-12
            assert sd[j] == pytest.approx(point_distances((a + t[j] * ab)[None], [prims[j]])[0][0, 0], abs=1e-12)
            assert dense.min() - sd[j] < 1e-6


def test_link_nearest_prunes_only_pairs_beyond_the_reach():
    rng = np.random.default_rng(7)
    prims = _solids(rng) + [Plane(id=9, pose=Pose(np.array([0.0, 0.0, -1.0])))]
    seg = rng.uniform(-4, 4, (12, 2, 3))
    radii = rng.uniform(0.05, 0.3, 12)
    full = link_nearest(seg, radii, prims, 1e6)
    near = link_nearest(seg, radii, prims, 1.0)
    inside = full.clearance < 1.0
    np.testing.assert_allclose(near.clearance[inside], full.clearance[inside])
    np.testing.assert_array_equal(near.obstacle_id[inside], full.obstacle_id[inside])
    assert np.all(np.isinf(near.clearance[~inside]) | (near.clearance[~inside] >= 1.0))


# ------------------------------------------------------------------ allowed contacts

def test_allowed_contacts_default_config_and_mask(model):
    default = default_allowed_contacts()
    assert default.allows('turret', GROUND_GROUP) and not default.allows('brush', GROUND_GROUP)
    allowed = allowed_contacts_from_config([{'link': 'brush', 'group': 'facade'}], model.link_names)
    assert allowed.allows('brush', 'facade') and allowed.allows('turret', GROUND_GROUP)
    mask = allowed.mask(['turret', 'brush', 'arm1'], [GROUND_GROUP, 'facade', ''])
    np.testing.assert_array_equal(mask, [[False, True, True], [True, False, True], [True, True, True]])
    world = [Plane(id=1, group='facade', pose=Pose(np.zeros(3))), Sphere(id=2, radius=1.0, pose=Pose(np.ones(3)))]
    assert [p.id for p in allowed.obstacles_for_link(world, 'brush')] == [2]
    assert [p.id for p in allowed.obstacles_for_link(world, 'arm1')] == [1, 2]
    with pytest.raises(ObstacleError, match=r'allowed_contacts\[0\].link: unknown link'):
        allowed_contacts_from_config([{'link': 'nose', 'group': 'facade'}], model.link_names)
    with pytest.raises(ObstacleError, match=r'allowed_contacts\[0\]'):
        allowed_contacts_from_config([{'link': 'brush'}], model.link_names)


def test_a_building_ground_is_the_ground_group_and_the_scenario_reads_allowed_contacts(model, tmp_path):
    box, ground = building(20, [29.2, 0.0, 0.0], [10.0, 30.0, 15.0])
    assert box.group == 'building' and ground.group == GROUND_GROUP
    sc = load_scenario('safety_building_entry', model)
    assert sc.allowed_contacts == default_allowed_contacts()
    doc = (tmp_path / 'brush.yaml')
    doc.write_text(open(sc.source).read() + 'allowed_contacts: [{link: brush, group: building}]\n')
    assert load_scenario(doc, model).allowed_contacts.allows('brush', 'building')


def test_sensors_and_capsules_on_a_link_ignore_its_allowed_groups(model, kin):
    """Below the ground, a sensor on the turret reports nothing (allowed), one on arm1 penetration;
    the turret capsule stands 0.6 m deep in the ground and is not flagged unless the contact is
    disallowed."""
    world = ObstacleSet(list(building(20, [29.2, 0.0, 0.0], [10.0, 30.0, 15.0])))
    prox = ProximityWorld(world, sensor_links=['turret', 'arm1'], link_names=model.link_names)
    s = prox.sensor_distances(np.array([[0.0, 0.0, -0.1], [0.0, 0.0, -0.1]]), 2.0)
    assert s.flags[0] & ProximityFlag.NO_OBSTACLE_IN_RANGE and not s.flags[0] & ProximityFlag.PENETRATION
    assert s.flags[1] & ProximityFlag.PENETRATION and s.distance[1] == pytest.approx(-0.1)
    kin.update(model.q_home)
    seg, radii = kin.link_capsules()
    links = prox.link_distances(seg, radii, 2.0)
    turret = model.link_names.index('turret')
    assert links.flags[turret] & ProximityFlag.NO_OBSTACLE_IN_RANGE
    strict = ProximityWorld(world, allowed=AllowedContacts(frozenset()), link_names=model.link_names)
    links = strict.link_distances(seg, radii, 2.0)
    assert links.flags[turret] & ProximityFlag.PENETRATION
    assert links.distance[turret] - radii[turret] == pytest.approx(-0.6)
    # and the controller halts for that one, not for the allowed one
    ctrl = Controller(model)
    free = no_obstacles(len(model.sensors))
    out = ctrl.step(model.q_home, np.zeros(12), None, free, DT, prox.link_distances(seg, radii, 2.0))
    assert out.status is ControlStatus.HOLD
    out = ctrl.step(model.q_home, np.zeros(12), None, free, DT, links)
    assert out.status is ControlStatus.HALT_FOR_COLLISION


def test_the_metrics_do_not_count_the_turret_on_the_ground(model):
    world = ObstacleSet(list(building(20, [29.2, 0.0, 0.0], [10.0, 30.0, 15.0])))
    log = RunLog(scenario='ground')
    log.add_obstacles(0.0, world)
    for t in (0.0, 0.5, 1.0):
        log.add_state(t, model.q_home, np.zeros(12))
    _, clr, where = boom_clearance_series(model, log, 10.0)
    assert clr.min() > 0.5 and where[0][0] != 'turret'
    _, clr, where = boom_clearance_series(model, log, 10.0, AllowedContacts(frozenset()))
    assert clr.min() == pytest.approx(-0.6) and where[0] == ('turret', 21)


# ------------------------------------------------------------------ the protective stop

def _tool_scene(model, kin, q, ahead):
    """A sphere (radius 0.3) on the tool axis, its surface ``ahead`` [m] from the brush capsule."""
    kin.update(q)
    tool_x = kin.tcp_rotation()[:, 0]
    centre = kin.tcp_position() + tool_x * (0.2 + ahead + 0.3)
    world = ObstacleSet([Sphere(id=5, radius=0.3, pose=Pose(centre))])
    return ProximityWorld(world, link_names=model.link_names), tool_x


def _links(kin, prox, q):
    kin.update(q)
    return prox.link_distances(*kin.link_capsules(), 2.0)


def test_an_obstacle_inside_the_protective_distance_stops_the_motion_within_one_period(model):
    """Manual mode, the tool moving along its axis at 0.1 m/s; a sphere appears 0.08 m ahead of the
    brush (no sensor sees it: only the capsule): the very next step reports PROTECTIVE_STOP with the
    task scale 0 and the commanded TCP velocity towards it falls to zero (within 2 s, no overshoot
    backwards); the brush never reaches the sphere (it travels v/kv = 0.033 m). Then a twist away
    from it moves the boom at once: motion away stays allowed."""
    kin = Kinematics(model)
    ctrl = Controller(model)
    free = no_obstacles(len(model.sensors))
    q, qd = np.array(model.q_home), np.zeros(12)
    kin.update(q)
    tool_x = kin.tcp_rotation()[:, 0]
    twist = np.concatenate((0.1 * tool_x, np.zeros(3)))
    empty = ProximityWorld(link_names=model.link_names)
    for _ in range(750):                     # up to speed, nothing near
        out = ctrl.step_velocity(q, qd, twist, free, DT, _links(kin, empty, q))
        q, qd = out.q_cmd, out.qd_cmd
    assert out.status is ControlStatus.OK
    kin.update(q)
    speed0 = float(tool_x @ (kin.jacobian_tcp()[:3] @ qd))
    assert speed0 > 0.09
    prox, _ = _tool_scene(model, kin, q, 0.08)
    brush = model.link_names.index('brush')
    out = ctrl.step_velocity(q, qd, twist, free, DT, _links(kin, prox, q))
    assert out.status is ControlStatus.PROTECTIVE_STOP and out.task_scale == 0.0
    assert out.info['protective_stop'] == len(model.sensors) + brush
    speeds, clearances = [], []
    for _ in range(1250):
        q, qd = out.q_cmd, out.qd_cmd
        links = _links(kin, prox, q)
        clearances.append(links.distance[brush] - model.link_radii[brush])
        kin.update(q)
        speeds.append(float(tool_x @ (kin.jacobian_tcp()[:3] @ qd)))
        out = ctrl.step_velocity(q, qd, twist, free, DT, links)
    # braked to rest: |v| decays as exp(-kv t) (kv = 3/s, the twist task at task scale 0)
    assert speeds[0] < speed0 and max(speeds[1000:]) < 1e-3 and min(speeds) > -1e-3
    assert min(clearances) > 0.0
    assert out.status is ControlStatus.PROTECTIVE_STOP                  # still pushed towards it: stopped
    # away from the obstacle: allowed
    away = -twist
    moved = []
    for _ in range(250):
        q, qd = out.q_cmd, out.qd_cmd
        out = ctrl.step_velocity(q, qd, away, free, DT, _links(kin, prox, q))
        assert out.status is not ControlStatus.PROTECTIVE_STOP
        kin.update(out.q_cmd)
        moved.append(float(tool_x @ (kin.jacobian_tcp()[:3] @ out.qd_cmd)))
    assert min(moved[1:]) < -0.05 * 0.1 and moved[-1] < moved[0]        # moving away, accelerating


def test_the_stop_zone_grows_with_the_approach_speed():
    from boom_core.control.terms.protective_stop import stop_zone_entry
    assert stop_zone_entry(0.14, -0.01, 0.15, 0.3, 0.005)
    assert not stop_zone_entry(0.14, 0.0, 0.15, 0.3, 0.005)             # standing: no stop
    assert not stop_zone_entry(0.14, +0.2, 0.15, 0.3, 0.005)            # moving away: no stop
    assert stop_zone_entry(0.25, -0.5, 0.15, 0.3, 0.005)                # 0.25 < 0.15 + 0.3 * 0.5
    assert not stop_zone_entry(0.31, -0.5, 0.15, 0.3, 0.005)
    assert not stop_zone_entry(0.01, -0.5, 0.0, 0.3, 0.005)             # distance 0: no stop zone


def test_the_tool_keeps_its_margin_or_the_boom_stops_before_it(model):
    """safety_tool_sphere (lockstep, the nodes' parameters): a sphere stops within the tool's safety
    margin of the path, next to the facade. Whenever the brush's clearance to it is below the margin,
    the controller had stopped the boom before (PROTECTIVE_STOP) and it is at rest; the scenario's
    expectation holds."""
    scenario = load_scenario('safety_tool_sphere', model)
    result = run_scenario(model, scenario, **default_sim_setup(model), duration=45.0)
    log = result.log
    kin = Kinematics(model)
    brush = model.link_names.index('brush')
    t, q, qd = log.arrays()
    stops = [ts for ts, src, text in log.statuses if src == 'boom_controller' and text == 'PROTECTIVE_STOP']
    worst = np.inf
    for i in range(0, len(t), 5):
        world = log.obstacles_at(t[i])
        if 7 not in world.ids:
            continue
        kin.update(q[i])
        seg, radii = kin.link_capsules()
        c = capsule_clearance(seg[brush:brush + 1], radii[brush:brush + 1], [world.get(7)]).minimum
        worst = min(worst, c)
        if c < scenario.safety_margin:
            assert stops and stops[0] <= t[i], (t[i], c)
            assert np.linalg.norm(kin.jacobian_tcp()[:3] @ qd[i]) < 0.02
    assert worst < 1.0                       # the sphere did come near the tool
    assert worst > 0.0


# ------------------------------------------------------------------ path tolerances

def test_path_tolerance_trips_on_a_growing_error_and_not_on_a_converging_one():
    params = ControllerParams.defaults()
    mon = PathTolerance()
    mon.configure(params)
    tol, window = params.path_tolerance_position, params.path_tolerance_time
    # a converging step response (critically damped PD from rest, 10x the tolerance): never trips
    for k in range(3000):
        tk = k * DT
        assert mon.update(10 * tol * (1 + 2 * tk) * np.exp(-2 * tk), 0.0, 0.0, DT) is None
    # an error growing past the tolerance: trips after the window, not before
    mon.reset()
    tripped = None
    for k in range(3000):
        if mon.update(0.5 * tol + 0.2 * k * DT, 0.0, 0.0, DT) is not None:
            tripped = k * DT
            break
    beyond = 0.5 * tol / 0.2
    assert tripped is not None and beyond + window <= tripped + DT <= beyond + window + 2 * DT
    # latched while the setpoint stays away, cleared by one within tolerance
    assert mon.update(2 * tol, 0.0, 0.0, DT) is not None
    assert mon.update(0.5 * tol, 0.0, 0.0, DT) is None and not mon.tripped
    # the stopped clock repeats the setpoint of the trip: the boom coasting into its tolerance does
    # not clear the stop (it would follow the same trajectory and trip again); a new setpoint does
    mon.reset()
    assert any(mon.update(2 * tol, 0.0, 0.0, DT, setpoint_time=3.0) for _ in range(int(1.1 * window / DT)))
    assert mon.update(0.5 * tol, 0.0, 0.0, DT, setpoint_time=3.0) is not None and mon.tripped
    assert mon.update(0.5 * tol, 0.0, 0.0, DT, setpoint_time=7.5) is None and not mon.tripped
    # a reference lead at max_lead (a stuck axis) trips too
    mon.reset()
    assert any(mon.update(0.0, 0.0, params.max_lead, DT) for _ in range(int(1.1 * window / DT)))


def test_a_stuck_actuator_stops_the_boom_with_a_status_within_2_s(model):
    """The paper's slew, the slew drive (beta1) stuck at t = 6 s: the controller reports
    PATH_TOLERANCE_VIOLATED within 2 s, stops the trajectory clock and the TCP comes to rest instead
    of chasing the setpoint."""
    scenario = load_scenario('paper', model)
    t_fault = 6.0
    result = run_scenario(model, scenario, **default_sim_setup(model), duration=12.0,
                          faults=[(t_fault, StuckActuator('beta1'))])
    log = result.log
    trips = [ts for ts, src, text in log.statuses if src == 'boom_controller' and text == 'PATH_TOLERANCE_VIOLATED']
    assert trips and t_fault < trips[0] <= t_fault + 2.0, trips[:1]
    after = [text for ts, src, text in log.statuses if src == 'boom_controller' and ts > trips[0]]
    assert set(after) <= {'PATH_TOLERANCE_VIOLATED', 'PROTECTIVE_STOP', 'HALT_FOR_COLLISION'}, set(after)
    t, q, qd = log.arrays()
    kin = Kinematics(model)
    kin.update(q[-1])
    assert np.linalg.norm(kin.jacobian_tcp()[:3] @ qd[-1]) < 5e-3         # at rest, not chasing


def test_the_path_tolerance_defaults_never_trigger_on_a_fault_free_run(model):
    """The paper's slew without faults: no PATH_TOLERANCE_VIOLATED (the shipped scenarios in
    test_sim.py end as expected with the same defaults)."""
    result = run_scenario(model, load_scenario('paper', model), **default_sim_setup(model), duration=12.0)
    texts = {text for _, src, text in result.log.statuses if src == 'boom_controller'}
    assert 'PATH_TOLERANCE_VIOLATED' not in texts and 'PROTECTIVE_STOP' not in texts
