"""Chaski over ROS 2: one managed dispatcher node per agent over DDS, robots behind the
ExecuteActivity action, and the ``chaski agent|robot|launch|monitor`` verbs (see README.md)."""

__all__: list[str] = []
