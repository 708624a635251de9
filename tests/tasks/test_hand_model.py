"""The Shadow Hand MJCF: structure, placement, actuators and the distal-joint coupling."""

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from tasks.entities.robots import HAND_JOINTS, ShadowHand


@pytest.fixture(scope="module")
def hand_physics():
    hand = ShadowHand()
    arena = mjcf.RootElement()
    # Mounted palm-up as in the reference (robot-facts B3).
    arena.attach(hand.mjcf_model).set_attributes(pos=[1, 1.25, 0.15], euler=[1.5708, 0, 3.14159])
    arena.option.timestep = 0.002
    return hand, mjcf.Physics.from_mjcf_model(arena)


def test_structure_and_placement(hand_physics):
    hand, physics = hand_physics
    model = physics.model
    assert model.nq == 24 and model.nu == 20 and model.ntendon == 4
    names = [physics.bind(j).element_id for j in hand.joints]
    assert names == list(range(24))  # qpos order is the reference order
    assert len(HAND_JOINTS) == 24
    assert float(np.sum(model.body_mass)) == pytest.approx(5.011, abs=1e-3)
    physics.forward()
    palm = physics.named.data.xpos["shadow_hand/palm"]
    np.testing.assert_allclose(palm, [1.0, 0.96, 0.14], atol=1e-3)


def test_each_actuator_moves_its_joint_toward_its_target(hand_physics):
    hand, physics = hand_physics
    model = physics.model
    for index, actuator in enumerate(hand.actuators):
        low, high = model.actuator_ctrlrange[index]
        joint = model.actuator_trnid[index, 0]
        for target in (low + 0.8 * (high - low), low + 0.2 * (high - low)):
            physics.reset()
            model.opt.gravity[:] = 0
            physics.data.ctrl[:] = model.actuator_ctrlrange.mean(axis=1)
            physics.data.ctrl[index] = target
            start = physics.data.qpos[joint].copy()
            for _ in range(300):
                mujoco.mj_step(model.ptr, physics.data.ptr)
            moved = physics.data.qpos[joint] - start
            assert np.sign(moved) == np.sign(target - start) or abs(target - start) < 1e-3, (
                actuator.name,
                target,
                start,
                physics.data.qpos[joint],
            )
            assert abs(physics.data.qpos[joint] - target) < abs(start - target) + 1e-6


def test_distal_joints_stay_coupled(hand_physics):
    hand, physics = hand_physics
    model = physics.model
    rng = np.random.default_rng(0)
    for _ in range(5):
        physics.reset()
        low, high = model.actuator_ctrlrange.T
        physics.data.ctrl[:] = rng.uniform(low, high)
        for _ in range(400):
            mujoco.mj_step(model.ptr, physics.data.ptr)
        qpos = physics.data.qpos
        for finger in ("FF", "MF", "RF", "LF"):
            j1 = qpos[HAND_JOINTS.index(finger + "J1")]
            j0 = qpos[HAND_JOINTS.index(finger + "J0")]
            # Tendon length 0.00705 J0 - 0.00805 J1 within +-0.001 (a soft band: small slack).
            assert abs(0.00705 * j0 - 0.00805 * j1) < 0.0013, (finger, j0, j1)
