"""The physics-release guard every resumable simulated output shares."""

import mujoco
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.sim import check_same_physics


def test_only_another_recorded_release_is_refused_in_one_line():
    check_same_physics(None, "old folder", "use a new --out")  # from before releases were kept
    check_same_physics(mujoco.__version__, "folder", "use a new --out")
    with pytest.raises(SeededGraspError) as err:
        check_same_physics("3.0.0", "runs/ev", "use a new --out")
    msg = str(err.value)
    assert msg.startswith("runs/ev was simulated with MuJoCo 3.0.0 and this is MuJoCo")
    assert "install mujoco==3.0.0 (constraints.txt) or use a new --out" in msg
    assert "\n" not in msg
