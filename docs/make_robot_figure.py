"""Draw docs/img/robot.png: the boom at home and at two other configurations (side view).

Run: .venv/bin/python docs/make_robot_figure.py
"""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src' / 'boom_core')]

import matplotlib  # noqa: E402
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from boom_core.robot.kinematics import Kinematics  # noqa: E402
from boom_core.robot.model import load_model  # noqa: E402


def main():
    model = load_model()
    kin = Kinematics(model)
    fig, ax = plt.subplots(figsize=(9, 5))
    configs = {'home': model.q_home,
               'folded': np.where(np.arange(12) < 5, model.q_min + 0.1, model.q_home),
               'raised': np.where(np.arange(12) < 5, model.q_max - 0.1, model.q_home)}
    for (name, q), color in zip(configs.items(), ('C0', '0.6', '0.4')):
        kin.update(q)
        seg, radii = kin.link_capsules()
        for (p0, p1), r in zip(seg, radii):
            ax.plot([p0[0], p1[0]], [p0[2], p1[2]], color=color, lw=max(1.0, 40 * r), solid_capstyle='round',
                    alpha=0.8)
        pts = kin.sensor_points()
        ax.plot(pts[:, 0], pts[:, 2], 'o', ms=3, color='C3')
        p = kin.tcp_position()
        ax.plot(p[0], p[2], '*', ms=12, color='C1')
        ax.annotate(name, p[[0, 2]], textcoords='offset points', xytext=(5, 5))
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('z [m]')
    ax.set_title(f'{model.name}: capsules (line width ~ radius), sensors (red), TCP (star)')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = ROOT / 'docs' / 'img' / 'robot.png'
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == '__main__':
    main()
