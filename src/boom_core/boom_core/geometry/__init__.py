"""Rotations and poses shared by every layer: quaternions, SO(3) log/exp, the geodesic (eq. 19-27), the TCP state."""
