"""The graph across two hosts: two network namespaces joined by a veth pair (docs/multi_host.md).

Host A runs the drive (``boom launch --only drive``), host B every other node and the recorder
(``boom launch --exclude drive``), both from the same launch file and scenario. Discovery uses
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and a Fast DDS profile with the UDPv4 transport only:
Fast DDS would otherwise pass data through shared memory between processes of one machine, which
network namespaces do not separate. The veth counters show that the traffic crossed the link
(/joint_states A -> B, /drive/command B -> A). The paper scenario must end collision free and at
the goal, judged from the recording by the code that judges the lockstep simulation.
``ip netns`` needs root (CAP_SYS_ADMIN); elsewhere the test is skipped and says why.
"""
import json
import os
import subprocess
import sys
import textwrap

import pytest
from boom_core.robot.kinematics import Kinematics
from boom_core.robot.model import load_model
from boom_core.simulation.lockstep import goal_pose
from boom_core.simulation.metrics import summarize
from boom_core.world.scenario import load_scenario
from boom_tools.report import read_mcap
from harness import NodeProcess

pytestmark = pytest.mark.graph
#: s, bound of the whole run (the motion takes ~41 s after the planner is up on a quiet machine)
MAX_DURATION = 240.0
#: bytes that must have crossed the veth in each direction (250 Hz /joint_states ~ 80 kB/s alone)
MIN_BYTES = 1_000_000
UDP_ONLY_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor><transport_id>udp4_only</transport_id><type>UDPv4</type></transport_descriptor>
  </transport_descriptors>
  <participant profile_name="udp4_only_participant" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp4_only</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""
#: waits (in host B) until the controller has reported TRAJECTORY_DONE without interruption for 3 s
WATCHER = textwrap.dedent('''
    import sys, time, rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node('two_hosts_watcher')
    state = {'since': None}
    def on_status(msg):
        if msg.data != 'TRAJECTORY_DONE':
            state['since'] = None
        elif state['since'] is None:
            state['since'] = time.monotonic()
    node.create_subscription(String, '/boom_controller/status', on_status, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    end = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if state['since'] is not None and time.monotonic() - state['since'] >= 3.0:
            print('settled', flush=True)
            sys.exit(0)
    sys.exit(1)
''')


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check, timeout=30)


@pytest.fixture
def two_hosts():
    """Namespaces ``A`` and ``B`` joined by a veth pair (10.213.7.1/24 in A, .2 in B); removed after."""
    tag = f'{os.getpid() % 100000}'
    ns, veth = (f'boomA{tag}', f'boomB{tag}'), (f'vbA{tag}', f'vbB{tag}')
    if os.geteuid() != 0:
        pytest.skip('ip netns needs root (CAP_SYS_ADMIN); not running as root')
    try:
        probe = _ip('netns', 'add', ns[0], check=False)
    except FileNotFoundError:
        pytest.skip('the ip command (iproute2) is not installed')
    if probe.returncode != 0:
        pytest.skip(f'ip netns is not permitted here: {probe.stderr.strip()}')
    try:
        _ip('netns', 'add', ns[1])
        _ip('link', 'add', veth[0], 'type', 'veth', 'peer', 'name', veth[1])
        for n, v, addr in ((ns[0], veth[0], '10.213.7.1/24'), (ns[1], veth[1], '10.213.7.2/24')):
            _ip('link', 'set', v, 'netns', n)
            _ip('-n', n, 'addr', 'add', addr, 'dev', v)
            _ip('-n', n, 'link', 'set', 'lo', 'up')
            _ip('-n', n, 'link', 'set', v, 'up')
            _ip('-n', n, 'route', 'add', '224.0.0.0/4', 'dev', v)      # SPDP multicast discovery
        yield ns, veth
    finally:
        for n in ns:
            _ip('netns', 'del', n, check=False)


def _veth_bytes(ns: str, veth: str) -> tuple[int, int]:
    stats = json.loads(_ip('-n', ns, '-s', '-j', 'link', 'show', veth).stdout)[0]['stats64']
    return stats['tx']['bytes'], stats['rx']['bytes']


def test_the_paper_scenario_runs_with_the_drive_on_another_host(two_hosts, tmp_path):
    (ns_a, ns_b), (veth_a, _) = two_hosts
    profile = tmp_path / 'udp4_only.xml'
    profile.write_text(UDP_ONLY_PROFILE)
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile),
           'FASTDDS_DEFAULT_PROFILES_FILE': str(profile), 'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    bag = tmp_path / 'paper_two_hosts.mcap'
    launch = [sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', 'paper', '--sigterm-timeout', '20',
              '--duration', str(MAX_DURATION)]
    host_a = NodeProcess(cmd=['ip', 'netns', 'exec', ns_a, *launch, '--only', 'drive', '--no-record'],
                         env=env, name='host_a').start()
    host_b = NodeProcess(cmd=['ip', 'netns', 'exec', ns_b, *launch, '--exclude', 'drive', '-o', str(bag)],
                         env=env, name='host_b').start()
    watcher = NodeProcess(cmd=['ip', 'netns', 'exec', ns_b, sys.executable, '-c', WATCHER, str(MAX_DURATION)],
                          env=env, name='watcher', expected_returncodes=(0, 1)).start()
    try:
        settled = watcher.wait_for_exit(MAX_DURATION + 30.0)
        code_b = host_b.stop(sigterm_timeout=20.0)
        code_a = host_a.stop(sigterm_timeout=20.0)
    finally:
        for p in (watcher, host_b, host_a):
            if p.running:
                p.stop()
    assert settled == 0, host_b.tail(40)
    assert (code_a, code_b) == (0, 0), host_a.tail() + host_b.tail()
    tx, rx = _veth_bytes(ns_a, veth_a)
    assert tx >= MIN_BYTES and rx >= MIN_BYTES, f'only {tx} B sent / {rx} B received by host A over the veth'
    model = load_model()
    scenario = load_scenario('paper', model)
    log = read_mcap(bag, 'paper')
    gp, gr = goal_pose(model, scenario, Kinematics(model))
    s = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    assert s.collision_samples == 0 and s.min_boom_clearance_m >= scenario.safety_margin, s
    assert s.goal_reached, s
