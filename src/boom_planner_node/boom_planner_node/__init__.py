"""Elastic-band TCP planner node: band, Bezier spline, time law, geodesic orientation, /tcp/trajectory."""
