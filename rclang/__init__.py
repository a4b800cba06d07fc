"""rclang: a robot motion language in the tradition of RCCL, with a calibrated precision move.

Nothing heavy is imported here: the embedding API (`run`, `check`, `Session`) loads on first use.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
