"""Suite-wide isolation: no test reads or writes the user's own store, history or cache."""

import os
import tempfile

_HOME = tempfile.mkdtemp(prefix="rclang-tests-")


def pytest_configure(config):
    os.environ.pop("RCLANG_STORE", None)
    os.environ["XDG_DATA_HOME"] = os.path.join(_HOME, "data")
    os.environ["XDG_CACHE_HOME"] = os.path.join(_HOME, "cache")
