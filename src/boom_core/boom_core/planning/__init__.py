"""TCP motion planning (paper sec. 3-4): elastic band, Bezier splines, time law, TCP trajectory, planner."""
