"""
ROS-free run-time core: every formula the agents run lives here.

Nothing in this subpackage imports rclpy or cvxpy (``test/test_import_boundary.py``); the
ROS nodes and the offline engine both drive the same objects. Methods sit in their slots
(``registry.py``: ``controllers/``, ``vehicles/``, ``allocators/``, ``observer.py``,
``eso.py``, ``uio.py``); offline designs are in ``ft_formation.design``.
"""
