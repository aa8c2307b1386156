"""Chaski wire protocol between agents as typed ROS 2 interfaces (not built yet).

This package is only laid out (ament_python skeleton); its issue has not landed, so it holds no code yet.
"""
