"""admit_course.notebook: the animation folder and the text tables of notebook 09."""
import doctest

import pytest

from admit_course import notebook as capstone
from admit_course.notebook import animation_path, format_table


def test_animation_path_is_under_the_package_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("ADMIT_COURSE_CACHE", str(tmp_path / "cache"))
    p = animation_path("teleop.gif")
    assert p == tmp_path / "cache" / "animations" / "teleop.gif"
    assert p.parent.is_dir() and not p.exists()
    assert animation_path("teleop.gif") == p          # a second call: the folder exists already


def test_animation_path_follows_xdg_cache_home(monkeypatch, tmp_path):
    from admit_course.cache import cache_dir

    monkeypatch.delenv("ADMIT_COURSE_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert animation_path("run.mp4") == cache_dir() / "animations" / "run.mp4" == tmp_path / "admit_course" / "animations" / "run.mp4"


@pytest.mark.parametrize("name", ["", "  ", "noext", ".gif", "a/b.gif", "..", "../x.gif", "a\\b.gif", None, 3])
def test_animation_path_rejects_names_that_are_not_bare_files(monkeypatch, tmp_path, name):
    monkeypatch.setenv("ADMIT_COURSE_CACHE", str(tmp_path))
    with pytest.raises(ValueError, match="name must"):
        animation_path(name)
    assert not (tmp_path / "animations").exists()


def test_format_table_aligns_and_formats_cells():
    text = format_table(["run", "clips", "e1 / w0", "ok"],
                        [["printed", 13933, [25.93, 0.3403], False], ["proposed", 0, [4.1e-12, 0.3357], True],
                         ["baseline", None, 1.5e6, "n/a"]])
    lines = text.splitlines()
    assert lines[0].split() == ["run", "clips", "e1", "/", "w0", "ok"]
    assert set(lines[1]) == {"-", " "}
    assert lines[2].split() == ["printed", "13933", "25.9,", "0.34", "no"]
    assert "4.10e-12, 0.336" in lines[3] and lines[3].endswith("yes")
    assert lines[4].split() == ["baseline", "—", "1.50e+06", "n/a"]
    assert len({len(line) for line in lines[:2]}) == 1                    # header as wide as the rule
    end = lines[2].index("13933") + len("13933")                         # numbers right-aligned
    assert lines[3][end - 2:end] == " 0"


def test_format_table_takes_numpy_values_and_an_alignment():
    import numpy as np

    text = format_table(["name", "value"], [["a", np.array([1.23456, 2.0])], ["bb", np.int64(7)], ["c", np.float64(0.5)]],
                        align="<<")
    assert text.splitlines()[2:] == ["a     1.23, 2", "bb    7", "c     0.5"]


def test_format_table_rejects_ragged_rows_and_bad_digits():
    with pytest.raises(ValueError, match="row 1 has 1 cells, the header 2"):
        format_table(["a", "b"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="digits must be an integer >= 1"):
        format_table(["a"], [[1.0]], digits=0)
    with pytest.raises(ValueError, match="align must be one '<' or '>' per column"):
        format_table(["a", "b"], [[1, 2]], align="<^")


def test_module_doctest(monkeypatch, tmp_path):
    monkeypatch.setenv("ADMIT_COURSE_CACHE", str(tmp_path))
    assert doctest.testmod(capstone).failed == 0
