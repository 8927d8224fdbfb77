"""Judging a fault's recording: the run's figures (``boom report``'s RunLog metrics) and the streams a
fault is judged on (commands, joint states, statuses, diagnostics counters), all from the MCAP file.

Times are the recorder's receive times (``log_time``, s since the epoch, the runner's clock) unless
named ``stamp`` (the publisher's header stamp).
"""
from __future__ import annotations

import pathlib
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

STATUS_TOPICS = ('/boom_controller/status', '/hydraulic_drive_sim/status', '/planner/status')


@dataclass
class Recording:
    """What a fault is judged on."""

    path: pathlib.Path
    summary: object = None                      # boom_core.simulation.metrics.RunSummary (None: no states)
    skipped: Counter = field(default_factory=Counter)
    cmd_t: np.ndarray = None                    # (n,) receive times of /drive/command
    cmd_stamp: np.ndarray = None                # (n,) their stamps (the controller's step time)
    cmd_q: np.ndarray = None                    # (n, 12)
    cmd_bad: int = 0                            # non-finite or undecodable commands
    js_t: np.ndarray = None                     # receive times of /joint_states
    js_stamp: np.ndarray = None                 # their stamps (the drive's simulated time)
    js_q: np.ndarray = None
    statuses: dict = field(default_factory=dict)   # topic -> [(t, text)]
    diagnostics: list = field(default_factory=list)  # (t, name, {key: value})
    salvaged: bool = False                      # the file was cut short: read through boom salvage

    def status_times(self, topic: str, prefix: str, after: float = -np.inf, before: float = np.inf) -> list:
        return [t for t, s in self.statuses.get(topic, ()) if s.startswith(prefix) and after <= t <= before]

    def diag_values(self, name: str, key: str) -> list[tuple[float, str]]:
        return [(t, v[key]) for t, n, v in self.diagnostics if n == name and key in v]


def load(path: pathlib.Path, scenario_name: str, command_topic: str = '/drive/command',
         until: float | None = None) -> Recording:
    """Decode the recording and summarize it as ``boom report`` does; the commands are those of
    ``command_topic`` (a remapped controller's, told apart from foreign ones). ``until`` [s since the
    epoch]: the run's end for the summary (the moment the runner stopped the graph: what follows is
    the shutdown, e.g. the controller braking on the stopped proximity node's missing data)."""
    from boom_core.robot.model import load_model
    from boom_core.simulation.lockstep import goal_pose
    from boom_core.simulation.metrics import summarize
    from boom_core.world.scenario import load_scenario
    from boom_ros.joint_msgs import JointMsgError, command_from_bytes, joint_state_from_bytes
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from boom_tools.report import _message_class, read_mcap
    from mcap.exceptions import McapError

    from boom_tools.recorder import salvage
    model = load_model()
    scenario = load_scenario(scenario_name, model)
    rec = Recording(pathlib.Path(path))
    try:
        with open(path, 'rb') as fh:
            make_reader(fh).get_summary()
    except (McapError, EOFError):               # cut short (a killed launcher): what was flushed
        path = pathlib.Path(path).with_suffix('.salvaged.mcap')
        salvage(rec.path, path)
        rec.salvaged = True
    log = read_mcap(path, scenario.name, model, skipped=rec.skipped)
    if until is not None:
        log.end_at(until)
    if log.t_state:
        gp, gr = goal_pose(model, scenario)
        rec.summary = summarize(model, log, gp, gr, scenario.safety_margin)
    cmd_t, cmd_stamp, cmd_q, js_t, js_stamp, js_q = [], [], [], [], [], []
    with open(path, 'rb') as fh:
        for schema, channel, message in make_reader(fh).iter_messages(
                topics=[command_topic, '/joint_states', '/diagnostics', *STATUS_TOPICS], log_time_order=True):
            t = message.log_time * 1e-9
            if channel.topic == command_topic:
                try:
                    s = command_from_bytes(message.data)
                except JointMsgError:
                    rec.cmd_bad += 1
                    continue
                cmd_t.append(t)
                cmd_stamp.append(s.stamp)
                cmd_q.append(s.q)
            elif channel.topic == '/joint_states':
                try:
                    s = joint_state_from_bytes(message.data)
                except JointMsgError:
                    continue
                js_t.append(t)
                js_stamp.append(s.stamp)
                js_q.append(s.q)
            elif channel.topic == '/diagnostics':
                msg = deserialize_message(message.data, _message_class(schema.name))
                for st in msg.status:
                    rec.diagnostics.append((t, st.name, {kv.key: kv.value for kv in st.values}))
            else:
                msg = deserialize_message(message.data, _message_class(schema.name))
                rec.statuses.setdefault(channel.topic, []).append((t, msg.data))
    rec.cmd_t, rec.cmd_stamp = np.array(cmd_t), np.array(cmd_stamp)
    rec.cmd_q = np.array(cmd_q).reshape(-1, 12)
    rec.js_t, rec.js_stamp, rec.js_q = np.array(js_t), np.array(js_stamp), np.array(js_q).reshape(-1, 12)
    return rec


def step_ratio(t: np.ndarray, q: np.ndarray, qd_max: np.ndarray, min_dt: float = 1e-3) -> tuple[float, float]:
    """``(ratio, t)``: the largest change between consecutive samples of ``q`` (n, 12) relative to what
    the velocity limit allows in their time difference, max_i |dq_i| / (qd_max_i max(dt, min_dt)), and
    the time of the later sample. 1.0 = a joint at its velocity limit; a jump is far above it.
    Samples are taken in the order of ``t`` (stamps: reception order may differ)."""
    if len(t) < 2:
        return 0.0, float('nan')
    order = np.argsort(t, kind='stable')
    t, q = t[order], q[order]
    dt = np.maximum(np.diff(t), min_dt)[:, None]
    r = np.max(np.abs(np.diff(q, axis=0)) / (qd_max[None, :] * dt), axis=1)
    k = int(np.argmax(r))
    return float(r[k]), float(t[k + 1])


def largest_change(t: np.ndarray, q: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """``(max_i |q_i(after) - q_i(before)|, gap)`` across the longest gap between consecutive samples
    in [t0, t1] (a stream that stopped and restarted: did it restart where it stopped?)."""
    sel = np.flatnonzero((t >= t0) & (t <= t1))
    if len(sel) < 2:
        return float('nan'), float('nan')
    gaps = np.diff(t[sel])
    k = int(np.argmax(gaps))
    a, b = sel[k], sel[k + 1]
    return float(np.max(np.abs(q[b] - q[a]))), float(gaps[k])


def period_p99(stamps: np.ndarray, t0: float, t1: float) -> float:
    """p99 of the differences of consecutive stamps in [t0, t1] [s] (a loop's period)."""
    s = np.sort(stamps[(stamps >= t0) & (stamps <= t1)])
    return float(np.percentile(np.diff(s), 99)) if len(s) > 10 else float('nan')


def in_limits(rec: Recording, q_min: np.ndarray, q_max: np.ndarray) -> bool:
    """Every recorded command finite and inside the limits (the drive's input)."""
    q = rec.cmd_q
    return rec.cmd_bad == 0 and bool(np.all(np.isfinite(q)) and np.all(q >= q_min - 1e-9) and np.all(q <= q_max + 1e-9))


def base_figures(rec: Recording) -> dict:
    """The figures every run reports: collisions, goal, tracking."""
    s = rec.summary
    if s is None:
        return {'collisions': 'no data', 'goal': False}
    return {**({'recording': 'salvaged'} if rec.salvaged else {}),'collisions': s.collision_samples, 'goal': s.goal_reached,
            'rms_mm': round(1e3 * s.tracking_rms_m, 1), 'max_mm': round(1e3 * s.tracking_max_m, 1),
            'clearance_m': round(s.min_boom_clearance_m, 3)}


def base_ok(figs: dict) -> bool:
    return figs.get('collisions') == 0 and bool(figs.get('goal'))
