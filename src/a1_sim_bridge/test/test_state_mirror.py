"""The viewer's mirror: the simulation's state copied, its derived quantities recomputed apart."""

import numpy as np

from a1_robot.course import load_course, resolve_course_path
from a1_robot.robot_config import load_robot_config
from a1_robot.stance_command import stance_lowcmd
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.state_mirror import StateMirror


def test_the_mirror_shows_the_stepped_state_and_is_independent_of_it():
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    mirror = StateMirror(core.model)
    cmd = stance_lowcmd(load_robot_config())
    cmd.q[0] += 0.3  # move a hip, so the state differs from the standing start
    for _ in range(50):
        core.step(cmd)
    mirror.copy_from(core.data)
    mirror.refresh()
    assert mirror.data.time == core.data.time
    np.testing.assert_array_equal(mirror.data.qpos, core.data.qpos)
    # SimCore's mj_step1 left positions and contacts of the same state: the mirror agrees.
    np.testing.assert_allclose(mirror.data.xpos, core.data.xpos, atol=1e-12)
    assert mirror.data.ncon == core.data.ncon > 0
    # Nothing done to the mirror reaches the simulation.
    mirror.model.geom_size[0, 0] += 1.0
    mirror.data.qpos[:] = 0.0
    assert core.model.geom_size[0, 0] != mirror.model.geom_size[0, 0]
    assert core.data.qpos.any()
