"""`boom report` on a recording: summary figures and the PNG of Fig. 6-8."""
import json
import pathlib

import pytest

from boom_tools import report

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'sample_paper_12s.mcap'


@pytest.mark.parametrize('stem, name', [('paper_20261214_140402', 'paper'), ('sample_paper_12s', 'paper'),
                                        ('x_unreachable_goal_1', 'unreachable_goal'),
                                        ('tree_facade_run', 'tree_facade')])
def test_the_scenario_is_found_in_the_file_name(stem, name):
    assert report.scenario_from_file_name(pathlib.Path(f'{stem}.mcap')) == name


def test_a_file_name_without_a_scenario_asks_for_one():
    with pytest.raises(SystemExit, match='--scenario'):
        report.scenario_from_file_name(pathlib.Path('recording.mcap'))


def test_report_of_the_sample_recording_writes_the_figure_and_the_summary(tmp_path, capsys):
    png, js = tmp_path / 'r.png', tmp_path / 'r.json'
    assert report.main([str(SAMPLE), '-o', str(png), '--json', str(js)]) == 0
    assert png.stat().st_size > 50_000 and png.read_bytes()[:4] == b'\x89PNG'
    summary = json.loads(js.read_text())
    assert summary['scenario'] == 'paper' and summary['collision_samples'] == 0
    assert summary['trajectories_received'] >= 1 and summary['tracking_max_m'] < 0.1
    out = capsys.readouterr().out
    assert 'min boom clearance' in out and 'TCP tracking' in out
