"""Marker tracking and the synthetic camera: frame in, bending out (pure functions, no I/O).

* :mod:`~softgrip_lab.vision.config`: HSV colors, finger marker patterns, camera settings.
* :mod:`~softgrip_lab.vision.markers`: colored blobs in a BGR frame (``detect_all``).
* :mod:`~softgrip_lab.vision.bending`: the paper's y per finger (``measure_frame``).
* :mod:`~softgrip_lab.sim.render`: frames of the twin's fingers (``render_frame``).
* :mod:`~softgrip_lab.vision.overlay`: the measurement drawn over its frame.

Every module but ``config`` needs OpenCV (the ``[lab]`` extra), so nothing is imported here:
the rig file can validate camera settings on a machine without it.
"""
