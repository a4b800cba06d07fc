"""The rclang language: syntax, static checking and the interpreter core.

It sees only `kinematics` and `controller`; everything else (motion planning, the cell, the
calibration service, the parameter store) reaches it through the host the embedder supplies.
"""
