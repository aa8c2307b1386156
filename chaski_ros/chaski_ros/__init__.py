"""Chaski dispatcher nodes: one rclpy node per arm over DDS (not built yet).

This package is only laid out (ament_python skeleton); its issue has not landed, so it holds no code yet.
"""
