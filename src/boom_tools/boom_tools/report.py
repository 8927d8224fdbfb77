"""``boom report FILE.mcap``: the paper's figures and the acceptance summary of a run.

Reads a recording of the node graph (or takes a :class:`~boom_core.simulation.runlog.RunLog`
from the lockstep simulation), computes :func:`boom_core.simulation.metrics.summarize`
and draws one PNG in the manner of the paper:

* Fig. 6: the x-y plane: obstacles at the start and at their moved positions,
  the global (joint-space) path, the deformed elastic band, the executed TCP path;
* Fig. 7: boom configurations from start to goal with the obstacles (3-D);
* Fig. 8: TCP orientation over time (rotation vector relative to the start)
  against the geodesic, and the angle to the goal;
* clearance and tracking error over time.
"""
from __future__ import annotations

import argparse
import importlib
from collections import Counter
import json
import pathlib
import sys

import numpy as np

from boom_core.robot.kinematics import Kinematics
from boom_core.simulation.metrics import RunSummary, boom_clearance_series, summarize, tcp_poses
from boom_core.robot.model import BoomModel, load_model
from boom_core.world.obstacles import Box, Cylinder, ObstacleSet, Plane, Sphere
from boom_core.geometry.orientation import log_so3, quat_to_matrix
from boom_core.planning.planner import initial_band_from_joint_line
from boom_core.simulation.runlog import RunLog
from boom_core.world.scenario import Scenario, list_scenarios, load_scenario
from boom_core.simulation.lockstep import goal_pose

TOPICS = ('/joint_states', '/tcp/trajectory', '/planner/band', '/obstacles', '/boom_controller/status',
          '/boom_controller/setpoint', '/planner/status', '/hydraulic_drive_sim/status', '/drive/pressures')


# ------------------------------------------------------------------ MCAP -> RunLog

def _message_class(schema_name: str):
    pkg, _, name = schema_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def read_mcap(path: str | pathlib.Path, scenario_name: str = '', model: BoomModel | None = None,
              skipped: Counter | None = None) -> RunLog:
    """Decode a recording into a RunLog (times: header stamps / log times in seconds).

    The run ends with the controller's last ``/drive/command``: the joint states after it are the
    shutdown (the drive extrapolates the last command, then brakes and holds) and are not part of
    the run (:meth:`RunLog.end_at`).

    A malformed message, or a physically impossible joint state (:mod:`boom_ros.plausibility`, judged
    on the log times against the last accepted state: a foreign publisher's values, a 1e6 m stroke)
    or a non-finite setpoint is skipped: counted per topic in ``skipped``, reported on stderr; the log
    holds the rest.
    """
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from boom_ros.joint_msgs import joint_state_from_msg
    from boom_ros.plausibility import JointPlausibility
    from boom_ros.obstacle_msgs import apply_marker_array
    from boom_ros.trajectory_msgs import trajectory_from_msg

    log = RunLog(scenario=scenario_name)
    world = ObstacleSet()
    classes: dict = {}
    plausible = JointPlausibility.of(model or load_model())
    skipped = Counter() if skipped is None else skipped
    first_reason: dict[str, str] = {}
    last_command = None
    pending = None                     # (stamp, effort) of the last joint state awaiting its pressures
    with open(path, 'rb') as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(topics=[*TOPICS, '/drive/command'],
                                                             log_time_order=True):
            if channel.topic == '/drive/command':
                last_command = message.log_time * 1e-9      # only its time is needed
                continue
            cls = classes.get(schema.name) or classes.setdefault(schema.name, _message_class(schema.name))
            msg = deserialize_message(message.data, cls)
            t_log = message.log_time * 1e-9
            topic = channel.topic
            try:
                if topic == '/joint_states':
                    sample = joint_state_from_msg(msg)
                    why = plausible.check(t_log, sample.q, sample.qd)
                    if why is not None:
                        raise ValueError(f'physically impossible: {why}')
                    log.add_state(sample.stamp, sample.q, sample.qd)
                    effort = np.asarray(msg.effort, dtype=float)
                    if len(effort) == len(sample.q) and np.all(np.isfinite(effort)):
                        if pending is not None:           # its pressures never came
                            log.add_drive(*pending, None)
                        pending = (sample.stamp, effort)
                elif topic == '/drive/pressures':
                    pressures = np.asarray(msg.data, dtype=float)
                    if pressures.size != 24 or not np.all(np.isfinite(pressures)):
                        raise ValueError(f'expected 24 finite chamber pressures, got {pressures.size} values')
                    if pending is not None:               # published right after its joint state
                        log.add_drive(*pending, pressures.reshape(12, 2))
                        pending = None
                elif topic == '/tcp/trajectory':
                    log.trajectories.append((t_log, trajectory_from_msg(msg)))
                elif topic == '/boom_controller/setpoint':
                    o = msg.pose.orientation
                    p = msg.pose.position
                    if not np.all(np.isfinite([p.x, p.y, p.z, o.x, o.y, o.z, o.w])):
                        raise ValueError('non-finite pose')
                    log.add_setpoint(_stamp(msg), np.array([p.x, p.y, p.z]),
                                     quat_to_matrix(np.array([o.x, o.y, o.z, o.w])))
                elif topic == '/planner/band':
                    nodes = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])
                    log.bands.append((t_log, nodes))
                elif topic == '/obstacles':
                    world, _ = apply_marker_array(world, msg)
                    log.add_obstacles(t_log, world)
                else:
                    log.add_status(t_log, topic.split('/')[1], msg.data)
            except ValueError as exc:  # a malformed or impossible message is skipped and counted, not fatal
                skipped[topic] += 1
                first_reason.setdefault(topic, f'at {t_log:.3f}: {exc}')
    if pending is not None:
        log.add_drive(*pending, None)
    if last_command is not None:
        log.end_at(last_command)
    for topic, n in skipped.items():
        print(f'[report] skipped {n} {topic} message(s); first {first_reason.get(topic, "")}', file=sys.stderr)
    return log


# ------------------------------------------------------------------ figures

def _draw_obstacles_xy(ax, world: ObstacleSet, style: dict, label: str | None = None) -> None:
    from matplotlib.patches import Circle, Polygon
    first = True
    for ob in world:
        lab = label if first else None
        c = ob.pose.position
        if isinstance(ob, Sphere):
            ax.add_patch(Circle(c[:2], ob.radius, label=lab, **style))
        elif isinstance(ob, Cylinder):
            axis = ob.pose.rotation[:, 2]
            if abs(axis[2]) > 0.9:   # vertical: a disc
                ax.add_patch(Circle(c[:2], ob.radius, label=lab, **style))
            else:                    # lying: its footprint
                half = 0.5 * ob.height * axis[:2]
                side = ob.radius * np.array([-axis[1], axis[0]]) / max(np.linalg.norm(axis[:2]), 1e-9)
                ax.add_patch(Polygon([c[:2] - half - side, c[:2] + half - side, c[:2] + half + side,
                                      c[:2] - half + side], label=lab, **style))
        elif isinstance(ob, Box):
            hx, hy = 0.5 * np.asarray(ob.size[:2])
            corners = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]])
            pts = (ob.pose.rotation @ corners.T).T + c
            ax.add_patch(Polygon(pts[:, :2], label=lab, **style))
        elif isinstance(ob, Plane):
            n = ob.normal
            if abs(n[2]) < 0.99:     # a vertical facade: its trace in the x-y plane
                d = np.array([-n[1], n[0]]) / np.linalg.norm(n[:2])
                p = c[:2]
                ax.plot(*np.array([p - 40 * d, p + 40 * d]).T, color=style.get('edgecolor', 'k'), lw=3,
                        alpha=0.5, label=lab)
        first = False


def _draw_boom_3d(ax, model: BoomModel, q: np.ndarray, color, alpha: float) -> None:
    kin = Kinematics(model)
    kin.update(q)
    seg, radii = kin.link_capsules()
    for (p0, p1), r in zip(seg, radii):
        ax.plot(*np.array([p0, p1]).T, color=color, lw=max(1.0, 12 * r), alpha=alpha)


def _draw_obstacles_3d(ax, world: ObstacleSet, color, alpha: float) -> None:
    u, v = np.mgrid[0:2 * np.pi:16j, 0:np.pi:8j]
    for ob in world:
        c = ob.pose.position
        if isinstance(ob, Sphere):
            r = ob.radius
            ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                              c[2] + r * np.cos(v), color=color, alpha=alpha, lw=0.5)
        elif isinstance(ob, Cylinder):
            axis = ob.pose.rotation[:, 2]
            ends = np.array([c - 0.5 * ob.height * axis, c + 0.5 * ob.height * axis])
            ax.plot(*ends.T, color=color, alpha=alpha, lw=max(1.0, 20 * ob.radius))
        elif isinstance(ob, Box):
            h = 0.5 * np.asarray(ob.size)
            for sx in (-1, 1):
                for sy in (-1, 1):
                    a = ob.pose.rotation @ np.array([sx * h[0], sy * h[1], -h[2]]) + c
                    b = ob.pose.rotation @ np.array([sx * h[0], sy * h[1], h[2]]) + c
                    ax.plot(*np.array([a, b]).T, color=color, alpha=alpha, lw=0.8)


def draw_report(model: BoomModel, log: RunLog, scenario: Scenario, summary: RunSummary,
                path: str | pathlib.Path, title: str = '') -> pathlib.Path:
    """Write the report PNG (Fig. 6, 7, 8 and the time series) to ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t, q, qd = log.arrays()
    pos, rot, _ = tcp_poses(model, q, qd)
    t_ref = summary.motion_start_s
    fig = plt.figure(figsize=(16, 16))
    fig.suptitle(title or f'scenario {scenario.name}: goal reached {summary.goal_reached}, '
                 f'min boom clearance {summary.min_boom_clearance_m:.3f} m, '
                 f'tracking RMS {1e3 * summary.tracking_rms_m:.1f} mm / max {1e3 * summary.tracking_max_m:.1f} mm')

    # Fig. 6: x-y plane
    ax = fig.add_subplot(3, 2, 1)
    w0 = log.obstacles[0][1] if log.obstacles else scenario.obstacles
    w1 = log.obstacles[-1][1] if log.obstacles else scenario.obstacles
    _draw_obstacles_xy(ax, w0, dict(facecolor='0.85', edgecolor='0.5'), 'obstacles at start')
    _draw_obstacles_xy(ax, w1, dict(facecolor='none', edgecolor='C3', ls='--'), 'obstacles at the end')
    for ob in w1:
        if ob.id in w0 and np.linalg.norm(ob.pose.position - w0.get(ob.id).pose.position) > 1e-3:
            a, b = w0.get(ob.id).pose.position, ob.pose.position
            ax.annotate('', b[:2], a[:2], arrowprops=dict(arrowstyle='->', color='C3'))
            ax.text(*a[:2], f' {ob.id}', color='0.3')
            ax.text(*b[:2], f" {ob.id}'", color='C3')
    if scenario.q_goal is not None:
        glob = initial_band_from_joint_line(model, scenario.q_start, scenario.q_goal, 50)
        ax.plot(glob[:, 0], glob[:, 1], ':', color='k', label='global path (joint-space line)')
    if log.bands:
        t_band, band = log.bands[-1]
        ax.plot(band[:, 0], band[:, 1], '.-', color='C2', ms=3, lw=0.8,
                label=f'elastic band (last published, t = {t_band - t_ref:.1f} s)')
    ax.plot(pos[:, 0], pos[:, 1], color='C0', lw=1.5, label='TCP executed')
    ax.set_aspect('equal')
    span = np.ptp(pos[:, :2], axis=0).max() if len(pos) else 10.0
    mid = pos[:, :2].mean(axis=0) if len(pos) else np.zeros(2)
    ax.set_xlim(mid[0] - 0.7 * span - 3, mid[0] + 0.7 * span + 3)
    ax.set_ylim(mid[1] - 0.7 * span - 3, mid[1] + 0.7 * span + 3)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title('Fig. 6: elastic band and obstacles (x-y plane)')
    ax.legend(fontsize=7, loc='best')
    ax.grid(alpha=0.3)

    # Fig. 7: configurations
    ax = fig.add_subplot(3, 2, 2, projection='3d')
    _draw_obstacles_3d(ax, w1, 'C3', 0.5)
    if len(q):
        for k, i in enumerate(np.linspace(0, len(q) - 1, 9).astype(int)):
            end = k in (0, 8)
            _draw_boom_3d(ax, model, q[i], 'C0' if end else '0.6', 0.9 if end else 0.5)
        ax.plot(*pos.T, color='C1', lw=1.0)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.set_title('Fig. 7: boom configurations start -> goal')

    # Fig. 8: orientation
    ax = fig.add_subplot(3, 2, 3)
    if len(rot):
        rv = np.array([log_so3(rot[0].T @ r) for r in rot])
        sp = []
        for ti in t:
            setpoint = log.setpoint_at(ti)
            sp.append(log_so3(rot[0].T @ setpoint[1]) if setpoint is not None else np.full(3, np.nan))
        sp = np.array(sp)
        for j, name in enumerate('xyz'):
            ax.plot(t - t_ref, np.degrees(rv[:, j]), color=f'C{j}', label=f'TCP rotation vector {name}')
            ax.plot(t - t_ref, np.degrees(sp[:, j]), '--', color=f'C{j}', lw=0.8, label=f'geodesic setpoint {name}')
        g = goal_pose(model, scenario)[1]
        ax.plot(t - t_ref, [np.degrees(np.linalg.norm(log_so3(r.T @ g))) for r in rot], color='k',
                label='angle to goal')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('[deg]')
    ax.set_title('Fig. 8: TCP orientation (relative to start) vs the geodesic')
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)

    # clearance and tracking
    ax = fig.add_subplot(3, 2, 4)
    ct, clr, _ = boom_clearance_series(model, log, 5.0)
    ax.plot(ct - t_ref, clr, color='C3', label='min boom clearance [m]')
    ax.axhline(scenario.safety_margin, color='C3', ls=':', label='safety margin')
    err = []
    for i, ti in enumerate(t):
        setpoint = log.setpoint_at(ti)
        err.append(np.linalg.norm(pos[i] - setpoint[0]) * 1e3 if setpoint is not None else np.nan)
    ax2 = ax.twinx()
    ax2.plot(t - t_ref, err, color='C0', lw=0.8, label='TCP tracking error [mm]')
    ax2.set_ylabel('tracking error [mm]', color='C0')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('clearance [m]', color='C3')
    ax.set_title('clearance and tracking')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper left', fontsize=7)
    ax2.legend(loc='upper right', fontsize=7)

    # the drives: chamber pressures and actuator forces next to the tracking error
    draw_drive(fig.add_subplot(3, 2, 5), fig.add_subplot(3, 2, 6), log, t_ref, t - t_ref, err)
    fig.tight_layout()
    out = pathlib.Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def draw_drive(ax_p, ax_f, log: RunLog, t_ref: float, t_err, err_mm) -> None:
    """The drive samples of ``log`` over time: chamber pressures [bar] (A solid, B dashed, one colour
    per actuator) on ``ax_p``, actuator forces on ``ax_f`` (s1..s6 [kN], beta1..beta6 [kN m] on a
    symlog scale: MN and N m in one plot), each with the TCP tracking error [mm] (``t_err``, ``err_mm``)
    on a twin axis. A log without drive samples (the kinematic plant) says so."""
    from boom_core.robot.model import JOINT_NAMES

    samples = [d for d in log.drive if d[1] is not None]
    for ax, what in ((ax_p, 'chamber pressures'), (ax_f, 'actuator forces')):
        ax.set_title(f'drives: {what} and TCP tracking error')
        ax.set_xlabel('t [s]')
        ax.grid(alpha=0.3)
        err_ax = ax.twinx()
        err_ax.plot(t_err, err_mm, color='k', lw=0.8, alpha=0.6, label='TCP tracking error [mm]')
        err_ax.set_ylabel('tracking error [mm]')
        err_ax.legend(loc='upper right', fontsize=7)
    if not samples:
        for ax in (ax_p, ax_f):
            ax.text(0.5, 0.5, 'no drive samples (kinematic plant)', transform=ax.transAxes, ha='center')
        return
    td = np.array([d[0] for d in samples]) - t_ref
    effort = np.array([d[1] for d in samples])
    with_p = [i for i, d in enumerate(samples) if d[2] is not None]
    if with_p:
        pr = np.array([samples[i][2] for i in with_p]) * 1e-5
        for j, name in enumerate(JOINT_NAMES):
            ax_p.plot(td[with_p], pr[:, j, 0], color=f'C{j % 10}', lw=0.7, label=f'{name} A')
            ax_p.plot(td[with_p], pr[:, j, 1], '--', color=f'C{j % 10}', lw=0.7)
    ax_p.set_ylabel('chamber pressure [bar abs] (A solid, B dashed)')
    ax_p.legend(fontsize=6, ncol=4, loc='upper left')
    for j, name in enumerate(JOINT_NAMES):
        ax_f.plot(td, effort[:, j] * 1e-3, color=f'C{j % 10}', lw=0.7, ls='-' if j < 6 else '--', label=name)
    ax_f.set_yscale('symlog', linthresh=1e-3)
    ax_f.set_ylabel('force [kN] (s1..s6) | torque [kN m] (beta1..beta6, dashed)')
    ax_f.legend(fontsize=6, ncol=4, loc='upper left')


def format_summary(summary: RunSummary) -> str:
    """The summary as aligned text lines."""
    s = summary
    return '\n'.join([
        f'scenario                 {s.scenario}',
        f'goal reached             {s.goal_reached}  (final error {1e3 * s.final_position_error_m:.3f} mm, '
        f'{s.final_orientation_error_deg:.4f} deg, speed {1e3 * s.final_tcp_speed_mps:.3f} mm/s)',
        f'min boom clearance       {s.min_boom_clearance_m:.3f} m at t={s.min_clearance_time_s - s.motion_start_s:.1f} s '
        f'({s.min_clearance_link} - obstacle {s.min_clearance_obstacle}); margin {s.safety_margin_m} m, '
        f'{s.collision_samples} samples below',
        f'TCP tracking             RMS {1e3 * s.tracking_rms_m:.2f} mm, max {1e3 * s.tracking_max_m:.2f} mm',
        f'orientation tracking     RMS {s.orientation_tracking_rms_deg:.3f} deg, max {s.orientation_tracking_max_deg:.3f} deg',
        f'duration                 {s.duration_s:.2f} s vs time-optimal {s.optimal_duration_s:.2f} s '
        f'(ratio {s.duration_ratio:.3f})',
        f'trajectories received    {s.trajectories_received}',
        f'statuses                 {json.dumps(s.statuses)}',
    ])


def scenario_from_file_name(path: pathlib.Path) -> str:
    """The scenario a recording's name mentions (``bags/<scenario>_<time>.mcap``, ``sample_<scenario>_...``)."""
    words = path.stem.split('_')
    known = sorted(list_scenarios(), key=len, reverse=True)
    for i in range(len(words)):
        for name in known:
            if '_'.join(words[i:i + name.count('_') + 1]) == name:
                return name
    raise SystemExit(f'{path}: no scenario name in the file name; pass --scenario (known: {known})')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='boom report', description=__doc__.splitlines()[0])
    parser.add_argument('file', help='MCAP recording')
    parser.add_argument('--scenario', default=None, help='scenario name or path (default: from the file name)')
    parser.add_argument('-o', '--output', default=None, help='PNG path (default: <file>.png)')
    parser.add_argument('--json', default=None, help='also write the summary as JSON here')
    parser.add_argument('--foxglove', default=None, metavar='OUT.mcap',
                        help='only write a Foxglove-ready copy (frames, scene, metrics added; boom_tools.foxglove_export)')
    args = parser.parse_args(argv)
    path = pathlib.Path(args.file)
    if args.foxglove:
        from boom_tools.foxglove_export import export
        added = export(path, args.foxglove)
        print(f'Foxglove-ready copy: {args.foxglove} (added {added}); open it in Foxglove with foxglove/boom_layout.json')
        return 0
    name = args.scenario or scenario_from_file_name(path)
    model = load_model()
    scenario = load_scenario(name, model)
    skipped: Counter = Counter()
    log = read_mcap(path, scenario.name, skipped=skipped)
    if skipped:
        print('skipped (malformed or physically impossible): '
              + ', '.join(f'{n} {t}' for t, n in sorted(skipped.items())))
    if not log.t_state:
        print(f'{path}: no /joint_states in the recording', file=sys.stderr)
        return 1
    gp, gr = goal_pose(model, scenario)
    summary = summarize(model, log, gp, gr, scenario.safety_margin, allowed_contacts=scenario.allowed_contacts)
    out = draw_report(model, log, scenario, summary, args.output or path.with_suffix('.png'))
    print(format_summary(summary))
    print(f'report: {out}')
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(summary.as_dict(), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
