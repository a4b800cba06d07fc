"""The XDG base directories rclang reads: each place that reads one uses an absolute value and
ignores a relative one (the spec calls it invalid), falling back to the default under the home."""

import os
from pathlib import Path

import pytest

from rclang.lang.parser import cache_dir
from rclang.params.store import default_store_dir
from rclang.repl.prompt import history_path


def _cache(environ):
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv("XDG_CACHE_HOME", raising=False)
        for name, value in environ.items():
            patch.setenv(name, value)
        return cache_dir()


HOME = Path(os.path.expanduser("~"))

# Each place: how it is asked, the variable it reads, its default base, and its path below the base.
PLACES = {
    "store": (
        default_store_dir,
        "XDG_DATA_HOME",
        HOME / ".local" / "share",
        Path("rclang", "store"),
    ),
    "history": (
        lambda environ: history_path(environ=environ),
        "XDG_DATA_HOME",
        HOME / ".local" / "share",
        Path("rclang", "history"),
    ),
    "parser cache": (_cache, "XDG_CACHE_HOME", HOME / ".cache", Path("rclang")),
}


@pytest.mark.parametrize("place", PLACES)
def test_an_absolute_xdg_directory_is_used(place, tmp_path):
    ask, variable, _, below = PLACES[place]
    assert ask({variable: str(tmp_path)}) == tmp_path / below


@pytest.mark.parametrize("value", ["", "data", "./data", "../data", "~/data"])
@pytest.mark.parametrize("place", PLACES)
def test_a_relative_xdg_directory_is_ignored_for_the_default(place, value):
    ask, variable, default, below = PLACES[place]
    assert ask({variable: value}) == default / below
