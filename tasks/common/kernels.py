"""Per-step task logic as pure array functions over named MuJoCo fields.

A `data` argument is anything with MjData's field names as attributes (`qpos`, `xpos`,
`site_xpos`, `mocap_pos`, `ctrl`, `sensordata`, ...): one simulation's `MjData` (arrays such as
`[nbody, 3]`) or the live `[num_envs, nbody, 3]` arrays bound from a `mujoco.batch.Batch`.
Every function indexes with a leading `...`, so the composer task and `BatchedGoalEnv` call the
very same code. Indices are resolved once per compiled model into a frozen layout.
"""

import dataclasses

import numpy as np

# The gripper always points down: 90 degrees about world y, quat (1, 0, 1, 0) normalised.
GRIPPER_DOWN_QUAT = np.array([1.0, 0.0, 1.0, 0.0]) / np.sqrt(2.0)
# One unit of action moves the mocap target 5 cm per control step (robot-facts A6).
POSITION_ACTION_SCALE = 0.05
# Finger servo targets are clamped to the actuators' control range (robot-facts A6).
FINGER_CTRL_RANGE = (0.0, 0.2)


def validate_action(action, action_dim: int, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
    """Checks an action's shape and values and clips it to [-1, 1].

    Args:
        action: array-like of shape `batch_shape + (action_dim,)`.
        action_dim: expected length of the last axis.
        batch_shape: expected leading shape (`()` for one environment).

    Returns:
        The clipped action as float64 (MuJoCo's number type).

    Raises:
        ValueError: wrong shape, not numbers, complex, or any NaN or infinite entry.
    """
    if np.iscomplexobj(action):
        raise ValueError("action is complex; actions are real numbers in [-1, 1]")
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be an array of numbers, got {action!r:.80}") from None
    expected = tuple(batch_shape) + (action_dim,)
    if array.shape != expected:
        raise ValueError(f"action has shape {array.shape}, expected {expected}")
    finite = np.isfinite(array)
    if not finite.all():
        bad = np.argwhere(~finite.reshape(-1, action_dim).all(axis=-1)).ravel()
        where = f" (environments {bad.tolist()[:10]})" if batch_shape else ""
        raise ValueError(f"action contains NaN or infinite values{where}: {array[~finite][:4]}")
    return np.clip(array, -1.0, 1.0)


def mat2euler(xmat):
    """Euler angles of rotation matrices, MuJoCo's rotating x-y-z convention.

    Args:
        xmat: [..., 9] row-major rotation matrices (MjData's `xmat` layout).

    Returns:
        [..., 3] angles (rad). Near gimbal lock the x angle is set to 0.
    """
    mat = np.asarray(xmat).reshape(xmat.shape[:-1] + (3, 3))
    cy = np.hypot(mat[..., 2, 2], mat[..., 1, 2])
    regular = cy > 1e-9
    angle_z = np.where(
        regular,
        -np.arctan2(mat[..., 0, 1], mat[..., 0, 0]),
        -np.arctan2(-mat[..., 1, 0], mat[..., 1, 1]),
    )
    angle_y = -np.arctan2(-mat[..., 0, 2], cy)
    angle_x = np.where(regular, -np.arctan2(mat[..., 1, 2], mat[..., 2, 2]), 0.0)
    return np.stack([angle_x, angle_y, angle_z], axis=-1)


@dataclasses.dataclass(frozen=True)
class FetchLayout:
    """Indices of everything the Fetch per-step logic reads or writes, for one compiled model.

    Attributes:
        gripper_body: body id of the gripper link (the weld's second body).
        gripper_mocap: mocap index of the body welded to the gripper.
        target_mocap: mocap index of the goal marker (the desired goal lives in the state).
        grip_site: site id of the grip point between the fingers.
        finger_qpos: qpos addresses of the right and left finger joints.
        finger_dof: dof addresses of the same joints.
        finger_actuators: actuator ids of the right and left finger servos.
        grip_linvel: sensordata address of the grip site's world linear velocity (3).
        object_body: body id of the object frame, or -1 without an object.
        object_linvel: sensordata address of the object's world linear velocity (3), or -1.
        object_angvel: sensordata address of the object's world angular velocity (3), or -1.
        block_gripper: whether the fingers are held closed (action[3] ignored).
        control_timestep: seconds per control step; velocities are reported per step.
    """

    gripper_body: int
    gripper_mocap: int
    target_mocap: int
    grip_site: int
    finger_qpos: tuple[int, int]
    finger_dof: tuple[int, int]
    finger_actuators: tuple[int, int]
    grip_linvel: int
    object_body: int
    object_linvel: int
    object_angvel: int
    block_gripper: bool
    control_timestep: float

    @property
    def has_object(self) -> bool:
        return self.object_body >= 0


def fetch_apply_action(data, layout: FetchLayout, action: np.ndarray) -> None:
    """Turns a validated action into mocap and finger targets, in place.

    The mocap target restarts from the gripper's current pose every step, so the weld never
    accumulates error (robot-facts A6).

    Args:
        data: MjData-like fields, leading batch axes allowed.
        layout: indices for the compiled model.
        action: [..., 4] in [-1, 1]: xyz displacement (x 5 cm) and finger opening.
    """
    gripper_pos = data.xpos[..., layout.gripper_body, :]
    target = gripper_pos + POSITION_ACTION_SCALE * action[..., :3]
    data.mocap_pos[..., layout.gripper_mocap, :] = target
    data.mocap_quat[..., layout.gripper_mocap, :] = GRIPPER_DOWN_QUAT
    fingers = list(layout.finger_actuators)
    if layout.block_gripper:
        data.ctrl[..., fingers] = 0.0
    else:
        finger_pos = data.qpos[..., list(layout.finger_qpos)]
        data.ctrl[..., fingers] = np.clip(finger_pos + action[..., 3:4], *FINGER_CTRL_RANGE)


# The named parts of the observations below, in order (GoalSpec.observation_fields): a name
# means the same quantity on every task that has it (tasks.adapter.feature_map).
FETCH_REACH_FIELDS = (("grip_pos", 3), ("gripper_state", 2), ("grip_velp", 3), ("gripper_vel", 2))
FETCH_OBJECT_FIELDS = (
    ("grip_pos", 3),
    ("object_pos", 3),
    ("object_rel_pos", 3),
    ("gripper_state", 2),
    ("object_euler", 3),
    ("object_velp_rel_grip", 3),
    ("object_velr", 3),
    ("grip_velp", 3),
    ("gripper_vel", 2),
)
HAND_STATE_FIELDS = (("hand_qpos", 24), ("hand_qvel", 24))
HAND_MANIPULATE_FIELDS = HAND_STATE_FIELDS + (
    ("object_velp", 3),
    ("object_velr_body", 3),
    ("object_pose", 7),
)
HAND_REACH_FIELDS = HAND_STATE_FIELDS + (("fingertip_pos", 15),)


def touch_fields(mode: str | None, count: int) -> tuple[tuple[str, int], ...]:
    """The touch readings' part of a hand observation (none without sensors)."""
    return () if mode is None or not count else ((f"touch_{mode}", count),)


def fetch_observe(data, layout: FetchLayout):
    """Reads the observation, achieved goal and desired goal.

    Observation order (robot-facts A9; velocities are displacements per control step):
    with an object, grip_pos 3, object_pos 3, object_rel_pos 3, gripper_state 2,
    object_rot 3 (Euler), object_velp 3 (relative to the grip), object_velr 3, grip_velp 3,
    gripper_vel 2 (25); without, grip_pos 3, gripper_state 2, grip_velp 3, gripper_vel 2 (10).

    Args:
        data: MjData-like fields with position and velocity stages current.
        layout: indices for the compiled model.

    Returns:
        `(observation [..., 25 or 10], achieved_goal [..., 3], desired_goal [..., 3])`, float64.
    """
    dt = layout.control_timestep
    grip_pos = data.site_xpos[..., layout.grip_site, :]
    grip_velp = data.sensordata[..., layout.grip_linvel : layout.grip_linvel + 3] * dt
    gripper_state = data.qpos[..., list(layout.finger_qpos)]
    gripper_vel = data.qvel[..., list(layout.finger_dof)] * dt
    desired_goal = data.mocap_pos[..., layout.target_mocap, :].copy()
    if not layout.has_object:
        observation = np.concatenate([grip_pos, gripper_state, grip_velp, gripper_vel], axis=-1)
        return observation, grip_pos.copy(), desired_goal
    object_pos = data.xpos[..., layout.object_body, :]
    object_rot = mat2euler(data.xmat[..., layout.object_body, :])
    object_velp = data.sensordata[..., layout.object_linvel : layout.object_linvel + 3] * dt
    object_velr = data.sensordata[..., layout.object_angvel : layout.object_angvel + 3] * dt
    observation = np.concatenate(
        [
            grip_pos,
            object_pos,
            object_pos - grip_pos,
            gripper_state,
            object_rot,
            object_velp - grip_velp,
            object_velr,
            grip_velp,
            gripper_vel,
        ],
        axis=-1,
    )
    return observation, object_pos.copy(), desired_goal


@dataclasses.dataclass(frozen=True, eq=False, kw_only=True)
class HandLayout:
    """Indices of the Shadow Hand's per-step logic, for one compiled model.

    Attributes:
        hand_qpos, hand_dof: [24] addresses of the hand joints (reference order).
        actuators: [20] actuator ids; ctrl_low, ctrl_high: their control ranges.
        actuator_qpos: [20] qpos address of each servo's joint; actuator_partner_qpos: the
            coupled distal joint of a J1 servo (-1 otherwise), for relative control.
        relative: servo targets relative to the current joint positions.
        fingertip_sites: [5] site ids of the finger tips (FF, MF, RF, LF, TH).
        touch_adr: sensordata addresses of the touch sensors appended to the observation
            (empty: no touch); touch_boolean: report contact (0/1) instead of the force.
    """

    hand_qpos: np.ndarray
    hand_dof: np.ndarray
    actuators: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    actuator_qpos: np.ndarray
    actuator_partner_qpos: np.ndarray
    relative: bool
    fingertip_sites: np.ndarray
    touch_adr: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, int))
    touch_boolean: bool = False


@dataclasses.dataclass(frozen=True, eq=False, kw_only=True)
class HandManipulateLayout(HandLayout):
    """HandLayout plus the object and its goal marker.

    Attributes:
        object_body, object_qpos, object_dof: the object's body and free-joint addresses.
        target_mocap: mocap index of the goal marker; marker_offset: where the marker is shown
            relative to the goal position (when the position is ignored).
    """

    object_body: int
    object_qpos: int
    object_dof: int
    target_mocap: int
    marker_offset: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False, kw_only=True)
class HandReachLayout(HandLayout):
    """HandLayout plus target_mocaps: [5] mocap indices of the fingertip goal markers."""

    target_mocaps: np.ndarray


def hand_apply_action(data, layout: HandLayout, action: np.ndarray) -> None:
    """Maps a validated action [..., 20] in [-1, 1] onto the servo targets (robot-facts B6).

    Absolute: ctrl = centre + action * half_range; relative: the centre is the joint's current
    position (a J1 servo's is qpos(J1) + qpos(J0)). Then clipped to the control range.
    """
    half_range = 0.5 * (layout.ctrl_high - layout.ctrl_low)
    if layout.relative:
        centre = data.qpos[..., layout.actuator_qpos]
        coupled = layout.actuator_partner_qpos >= 0
        partner = data.qpos[..., np.where(coupled, layout.actuator_partner_qpos, 0)]
        centre = centre + np.where(coupled, partner, 0.0)
    else:
        centre = 0.5 * (layout.ctrl_high + layout.ctrl_low)
    ctrl = np.clip(centre + action * half_range, layout.ctrl_low, layout.ctrl_high)
    data.ctrl[..., layout.actuators] = ctrl


def hand_touch(data, layout: HandLayout):
    """The touch readings [..., n] of the layout's sensors (0/1 when touch_boolean)."""
    touch = data.sensordata[..., layout.touch_adr]
    return (touch > 0.0).astype(touch.dtype) if layout.touch_boolean else touch


def _hand_state(data, layout: HandLayout):
    return [data.qpos[..., layout.hand_qpos], data.qvel[..., layout.hand_dof]]


def hand_manipulate_observe(data, layout: HandManipulateLayout):
    """Observation (61), achieved goal and desired goal (7 each: position + quaternion).

    Order (robot-facts B9): hand qpos 24, hand qvel 24, object linear velocity 3 (world),
    object angular velocity 3 (body frame, MuJoCo's free-joint convention), object pose 7,
    then the touch readings when the layout has any.
    """
    adr, dof = layout.object_qpos, layout.object_dof
    pose = data.qpos[..., adr : adr + 7]
    parts = [*_hand_state(data, layout), data.qvel[..., dof : dof + 6], pose]
    observation = np.concatenate(parts + [hand_touch(data, layout)], axis=-1)
    desired = np.concatenate(
        [
            data.mocap_pos[..., layout.target_mocap, :] - layout.marker_offset,
            data.mocap_quat[..., layout.target_mocap, :],
        ],
        axis=-1,
    )
    return observation, pose.copy(), desired


def hand_reach_observe(data, layout: HandReachLayout):
    """Observation (63: hand qpos 24, qvel 24, fingertip positions 15, then any touch readings),
    achieved goal (the 15 fingertip coordinates) and desired goal (the 5 markers), robot-facts
    B10."""
    batch = data.qpos.shape[:-1]
    tips = data.site_xpos[..., layout.fingertip_sites, :].reshape(*batch, 15)
    observation = np.concatenate(
        [*_hand_state(data, layout), tips, hand_touch(data, layout)], axis=-1
    )
    desired = data.mocap_pos[..., layout.target_mocaps, :].reshape(*batch, 15)
    return observation, tips.copy(), desired
