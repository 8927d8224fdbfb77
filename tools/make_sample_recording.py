"""Record bags/sample_paper_12s.mcap: the first 12 s of /joint_states of `boom launch --scenario paper`.

Starts the launch (its recorder writes the file), watches /joint_states and /planner/band from a
private rclpy context and sends the launch SIGINT once the joint-state stamps span SECONDS and a band
was published, so the file holds what its name says. Usage:

    python tools/make_sample_recording.py [OUT.mcap] [SECONDS]
"""
import signal
import subprocess
import sys
import threading
import time


def main(out: str = 'bags/sample_paper_12s.mcap', seconds: float = 12.0) -> int:
    import rclpy
    from nav_msgs.msg import Path
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    launch = subprocess.Popen([sys.executable, '-m', 'boom_tools.cli', 'launch', '--scenario', 'paper', '-o', out])
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    node = rclpy.create_node('sample_recording_watcher', context=ctx)
    seen = {'first': None, 'last': None, 'band': False}
    done = threading.Event()

    def on_js(msg):
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        seen['first'] = seen['first'] or t
        seen['last'] = t
        if seen['band'] and t - seen['first'] >= seconds + 0.2:
            done.set()
    node.create_subscription(JointState, '/joint_states', on_js, 10)
    node.create_subscription(Path, '/planner/band', lambda _m: seen.__setitem__('band', True), QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    t0 = time.monotonic()
    while not done.is_set() and launch.poll() is None and time.monotonic() - t0 < 300:
        executor.spin_once(timeout_sec=0.1)
    launch.send_signal(signal.SIGINT)
    code = launch.wait(60)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    print(f'joint states {seen["first"]} .. {seen["last"]}, band {seen["band"]}; launch exit {code}')
    return 0 if done.is_set() and code == 0 else 1


if __name__ == '__main__':
    sys.exit(main(*[f(a) for f, a in zip((str, float), sys.argv[1:])]))
