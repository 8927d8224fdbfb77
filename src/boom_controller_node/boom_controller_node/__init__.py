"""Acceleration-level redundancy-resolved IK controller node (paper eq. 3-4)."""
