"""The Foxglove layout of the boom (foxglove/boom_layout.json), built with foxglove-sdk's layout model.

Left: the 3D panel (fixed frame ``world``; the URDF on /robot_description placed by the frames of
/boom_view/tf, the scene of /boom_view/scene, the markers of /obstacles and /visualization and the
band /planner/band). Right: plots of the TCP tracking error and the whole-boom clearance
(/boom_view/metrics), the statuses of planner, controller and drive over time, and the last
/diagnostics. The topics are those of a live ``boom view`` and of a ``boom report --foxglove``
copy. Regenerate the file with ``python -m boom_tools.layout`` (a test compares it).
"""
from __future__ import annotations

import json
import pathlib
import sys

import foxglove.layouts as fl

from boom_tools.view import METRICS_TOPIC, SCENE_TOPIC, TF_TOPIC

#: the status topics shown over time (std_msgs/String, field data)
STATUS_TOPICS = ('/planner/status', '/boom_controller/status', '/hydraulic_drive_sim/status')
#: every topic the layout names (a test checks that each one exists)
LAYOUT_TOPICS = ('/robot_description', TF_TOPIC, SCENE_TOPIC, '/obstacles', '/visualization', '/planner/band',
                 METRICS_TOPIC, *STATUS_TOPICS, '/diagnostics')


def boom_layout() -> fl.Layout:
    """The layout: 3D view | (tracking and clearance plots, statuses, diagnostics)."""
    visible = fl.BaseRendererBaseSettings(visible=True)
    three_d = fl.ThreeDeePanel(title='boom (world)', config=fl.ThreeDeeConfig(
        fixed_frame='world', follow_tf='world',
        topics={'/robot_description': fl.BaseRendererUrdfTopicSettings(visible=True),
                TF_TOPIC: visible, SCENE_TOPIC: visible, '/obstacles': visible, '/visualization': visible,
                '/planner/band': visible},
        layers={'grid': fl.BaseRendererGridLayerSettings()}))
    tracking = fl.PlotPanel(title='TCP tracking error [m]', config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=f'{METRICS_TOPIC}.tracking_error_m', label='|p_tcp - p_setpoint|')]))
    clearance = fl.PlotPanel(title='min boom clearance [m]', config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=f'{METRICS_TOPIC}.min_clearance_m', label='capsule - obstacle')]))
    statuses = fl.StateTransitionsPanel(title='statuses', config=fl.StateTransitionsConfig(paths=[
        fl.StateTransitionsSeries(value=f'{t}.data', label=t.split('/')[1]) for t in STATUS_TOPICS]))
    diagnostics = fl.RawMessagesPanel(title='diagnostics', config=fl.RawMessagesConfig(topic_path='/diagnostics'))
    right = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=tracking), fl.SplitItem(content=clearance), fl.SplitItem(content=statuses),
        fl.SplitItem(content=diagnostics)])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=2, content=three_d), fl.SplitItem(proportion=1, content=right)]))


def layout_text() -> str:
    """The layout as indented JSON (the file's content)."""
    return json.dumps(json.loads(boom_layout().to_json()), indent=2) + '\n'


def default_layout_path() -> pathlib.Path:
    """``foxglove/boom_layout.json`` of the repository (next to config/)."""
    from boom_core.robot.model import default_config_dir
    return default_config_dir().parent / 'foxglove' / 'boom_layout.json'


def main(argv: list[str] | None = None) -> int:
    """Write the layout JSON (default foxglove/boom_layout.json)."""
    argv = sys.argv[1:] if argv is None else argv
    path = pathlib.Path(argv[0]) if argv else default_layout_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(layout_text(), encoding='utf-8')
    print(f'layout: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
