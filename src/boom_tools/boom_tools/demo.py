"""``boom demo``: the main job.

Until the full graph exists this prints the robot model and the TCP pose at
the home configuration.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from boom_core.kinematics import Kinematics
from boom_core.model import JOINT_NAMES, load_model
from scipy.spatial.transform import Rotation


def describe_model(path: str | None = None) -> str:
    """A human-readable summary of the model and its home TCP pose."""
    model = load_model(path)
    kin = Kinematics(model)
    kin.update(model.q_home)
    lines = [f'model {model.name} ({model.source})',
             f'{"coordinate":<8s} {"min":>8s} {"max":>8s} {"vel":>6s} {"acc":>6s} {"home":>8s}']
    for i, name in enumerate(JOINT_NAMES):
        lines.append(f'{name:<8s} {model.q_min[i]:8.3f} {model.q_max[i]:8.3f} {model.qd_max[i]:6.2f} '
                     f'{model.qdd_max[i]:6.2f} {model.q_home[i]:8.3f}')
    lines.append(f'links: {", ".join(model.link_names)}')
    lines.append(f'sensors: {len(model.sensors)} ({", ".join(model.sensor_names)})')
    p = kin.tcp_position()
    rpy = Rotation.from_matrix(kin.tcp_rotation()).as_euler('xyz', degrees=True)
    lines.append(f'TCP at home: position [m] {np.array2string(p, precision=3)}, '
                 f'roll/pitch/yaw [deg] {np.array2string(rpy, precision=2)}')
    sv = np.linalg.svd(kin.jacobian_tcp(), compute_uv=False)
    lines.append(f'J_tcp singular values at home: {np.array2string(sv, precision=3)}')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='boom demo', description=__doc__)
    parser.add_argument('--robot', default=None, help='robot description YAML (default config/boom.yaml)')
    args = parser.parse_args(argv)
    print(describe_model(args.robot))
    return 0


if __name__ == '__main__':
    sys.exit(main())
