"""Chaski PyBullet simulator of two Barrett WAM arms and the shared ball workspace (not built yet).

This package is only laid out (ament_python skeleton); its issue has not landed, so it holds no code yet.
"""
