"""Reactive motion planning for mobile robots: APF, Velocity Obstacles and the
hybrid IAPF-MVVO, with every internal quantity logged to Rerun.

Reference: "Motion Planning for Mobile Robots, Combining Artificial Potential
Field and Velocity Obstacle Algorithms" (IAPF-MVVO); see ../README.md.
"""
