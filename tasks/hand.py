"""The Shadow Hand tasks: in-hand manipulation of a block, an egg and a pen.

One `HandManipulateTask` configured by the object and the target modes (robot-facts B8). It
keeps the goal in the simulation state on mocap markers and routes the
per-step logic through `tasks.common.kernels` like the Fetch tasks, so `GoalEnv`,
`BatchedGoalEnv` and training work unchanged. `HandReachTask` (robot-facts B10) moves
fingertips to targets shown by five mocap markers.
"""

import itertools

import mujoco
import numpy as np
from dm_control import composer
from scipy.spatial.transform import Rotation

from tasks.base import GoalTask
from tasks.common import kernels, registry
from tasks.common.assets import asset_path
from tasks.common.goals import GoalSpec, pose_goal_fns, position_goal_fns, quaternion_multiply
from tasks.entities.props import TargetMarker, check_prop, hand_object
from tasks.entities.robots import FINGERTIPS, ShadowHand
from tasks.goal_settings import FACES, RotationRegion

MOUNT_POS = (1.0, 1.25, 0.15)
MOUNT_EULER = (1.5708, 0.0, 3.14159)
OBJECT_START = np.array([1.0, 0.87, 0.2])
OBJECT_START_NOISE = 0.005
# Targets are offsets from the object's current position (robot-facts B8).
TARGET_RANGE = np.array([[-0.04, 0.04], [-0.06, 0.02], [0.0, 0.06]])
ROTATION_THRESHOLD = 0.1
SETTLE_STEPS = 10  # control steps with a = 0 before an episode (robot-facts B8)
MARKER_OFFSET = np.array([0.15, 0.0, 0.0])  # where the target shows when position is ignored
PEN_START_QUAT = np.array([0.7702, -0.4207, 0.4207, -0.2298])
ACTION_DIM = 20
TOUCH_MODES = (None, "boolean", "continuous")
# HandReach (robot-facts B10): the start pose in HAND_JOINTS order, and where tips meet.
REACH_INITIAL_QPOS = np.array([
    -0.1651, -0.3197,
    0.1434, 0.3203, 0.7126, 0.6705,
    0.0002, 0.3153, 0.7660, 0.7323,
    0.0004, 0.3674, 0.7120, 0.6699,
    0.0525, -0.1362, 0.3987, 0.7416, 0.7041,
    0.0037, 0.5506, -0.0145, -0.0015, -0.7895,
])  # fmt: skip
REACH_MEETING_OFFSET = np.array([0.0, -0.09, 0.05])  # from the palm
REACH_MEETING_NOISE = 0.005
REACH_STOP_SHORT = 0.005  # each moving tip stops this far from the meeting point
REACH_KEEP_INITIAL = 0.1  # probability that the goal is the initial fingertip positions
REACH_THRESHOLD = 0.01


def _axis_angle_quat(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _parallel_quats() -> np.ndarray:
    """The 24 rotations that map the cube onto itself (axis-aligned orientations)."""
    quats = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            matrix = np.zeros((3, 3))
            for row, (col, sign) in enumerate(zip(perm, signs)):
                matrix[row, col] = sign
            if np.linalg.det(matrix) > 0:
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, matrix.ravel())
                quats.append(quat)
    return np.array(quats)


PARALLEL_QUATS = _parallel_quats()


def _up_face(quat) -> str:
    """The object-frame face ("+x" ... "-z") that points up after rotation `quat` (w, x, y, z)."""
    up = Rotation.from_quat(quat, scalar_first=True).inv().apply([0.0, 0.0, 1.0])
    axis = int(np.argmax(np.abs(up)))
    return ("+" if up[axis] > 0 else "-") + "xyz"[axis]


PARALLEL_UP_FACES = tuple(_up_face(quat) for quat in PARALLEL_QUATS)
# Draws of the reference's xyz distribution before a cone of goal orientations gives up.
CONE_TRIES = 10_000


def sample_rotation(mode: str, random_state, region: RotationRegion | None = None) -> np.ndarray:
    """A unit quaternion for a rotation mode: "z", "parallel" or "xyz" (robot-facts B8),
    inside `region` (a goal setting's range of yaw, up faces or cone; None: anywhere)."""
    region = region or RotationRegion()
    z_turn = _axis_angle_quat([0, 0, 1], random_state.uniform(*region.yaw_range))
    if mode == "z":
        return z_turn
    if mode == "parallel":
        allowed = [
            index
            for index, face in enumerate(PARALLEL_UP_FACES)
            if region.up_faces is None or face in region.up_faces
        ]
        choice = allowed[random_state.randint(len(allowed))]
        return quaternion_multiply(z_turn, PARALLEL_QUATS[choice])
    if mode == "xyz":
        cosine = np.cos(region.cone_angle)
        for _ in range(CONE_TRIES):
            axis = random_state.uniform(-1.0, 1.0, size=3)
            quat = _axis_angle_quat(axis, random_state.uniform(-np.pi, np.pi))
            if region.cone_axis is None:
                return quat
            z_axis = Rotation.from_quat(quat, scalar_first=True).apply([0.0, 0.0, 1.0])
            if np.dot(z_axis, region.cone_axis) / np.linalg.norm(region.cone_axis) >= cosine:
                return quat
        raise ValueError(f"no orientation found in the cone {region}")
    raise ValueError(f"unknown rotation mode {mode!r}; expected z, parallel or xyz")


def check_rotation_region(region: RotationRegion, mode: str) -> None:
    """ValueError unless `region` suits rotation `mode` (yaw for z and parallel, faces for
    parallel, a cone for xyz) and its numbers are sound."""
    low, high = region.yaw_range
    if not (np.isfinite([low, high]).all() and low <= high):
        raise ValueError(
            f"goal_rotation yaw_range must be finite with low <= high, got {low, high}"
        )
    if region.yaw_range != RotationRegion().yaw_range and mode == "xyz":
        raise ValueError("goal_rotation yaw_range needs a rotate_z or rotate_parallel task")
    if region.up_faces is not None:
        if mode != "parallel":
            raise ValueError("goal_rotation up_faces needs a rotate_parallel task")
        unknown = [face for face in region.up_faces if face not in FACES]
        if unknown or not region.up_faces:
            raise ValueError(
                f"goal_rotation up_faces must be some of {FACES}, got {region.up_faces}"
            )
    if region.cone_axis is not None:
        if mode != "xyz":
            raise ValueError("goal_rotation cone_axis needs a task with xyz goal rotations")
        if not (np.isfinite(region.cone_axis).all() and np.linalg.norm(region.cone_axis) > 0):
            raise ValueError(f"goal_rotation cone_axis must be a direction, got {region.cone_axis}")
        if not 0 < region.cone_angle <= np.pi:
            raise ValueError(
                f"goal_rotation cone_angle must be in (0, pi], got {region.cone_angle}"
            )


class _HandTaskBase(GoalTask):
    """Shared hand set-up (arena, mounted hand, action mapping), for manipulation and reach."""

    def __init__(
        self,
        *,
        episode_length,
        relative_control,
        touch_sensors=None,
        control_timestep=0.04,
        physics_timestep=0.002,
    ):
        if touch_sensors not in TOUCH_MODES:
            raise ValueError(f"touch_sensors must be one of {TOUCH_MODES}, got {touch_sensors!r}")
        self._touch = touch_sensors
        self._arena = composer.Arena(xml_path=str(asset_path("hand", "scene.xml")))
        self._hand = ShadowHand(touch_sensors=touch_sensors is not None)
        frame = self._arena.attach(self._hand)
        frame.pos, frame.euler = list(MOUNT_POS), list(MOUNT_EULER)
        self._relative_control = bool(relative_control)
        self._layout = None  # resolved in after_compile
        self._init_goal_task(
            episode_length=episode_length,
            control_timestep=control_timestep,
            physics_timestep=physics_timestep,
        )

    @property
    def root_entity(self):
        return self._arena

    @property
    def hand(self) -> ShadowHand:
        return self._hand

    @property
    def goal_spec(self) -> GoalSpec:
        return self._goal_spec

    @property
    def layout(self):
        if self._layout is None:
            raise RuntimeError("the task's layout exists once its physics is compiled")
        return self._layout

    @property
    def observation_stage(self) -> int:
        if self._touch is None:
            return mujoco.mjtStage.mjSTAGE_VEL
        return mujoco.mjtStage.mjSTAGE_ACC  # touch reads the contact forces of the new state

    @property
    def touch_dim(self) -> int:
        """Touch readings appended to the observation (0 without touch sensors)."""
        return len(self._hand.touch_sensors)

    def _hand_layout(self, physics) -> dict:
        model = physics.model
        joints = [physics.bind(j) for j in self._hand.joints]
        actuators = [physics.bind(a) for a in self._hand.actuators]
        actuator_ids = [int(a.element_id) for a in actuators]
        ctrl_range = model.actuator_ctrlrange[actuator_ids]
        # The joint each servo drives; a J1 servo's "current position" in relative control is
        # qpos(J1) + qpos(J0), as in the reference.
        joint_of = [int(model.actuator_trnid[i, 0]) for i in actuator_ids]
        partner = []
        for joint_id in joint_of:
            name = model.id2name(joint_id, "joint")
            coupled = name.endswith("J1") and not name.split("/")[-1].startswith("TH")
            partner.append(model.name2id(name[:-1] + "0", "joint") if coupled else -1)
        return dict(
            hand_qpos=np.array([int(j.qposadr) for j in joints]),
            hand_dof=np.array([int(j.dofadr) for j in joints]),
            actuators=np.array(actuator_ids),
            ctrl_low=ctrl_range[:, 0].copy(),
            ctrl_high=ctrl_range[:, 1].copy(),
            actuator_qpos=np.array([int(model.jnt_qposadr[j]) for j in joint_of]),
            actuator_partner_qpos=np.array(
                [int(model.jnt_qposadr[p]) if p >= 0 else -1 for p in partner]
            ),
            relative=self._relative_control,
            fingertip_sites=np.array(
                [int(physics.bind(s).element_id) for s in self._hand.fingertips]
            ),
            touch_adr=np.array(
                [int(physics.bind(s).adr) for s in self._hand.touch_sensors], dtype=int
            ),
            touch_boolean=self._touch == "boolean",
        )

    def _settle(self, physics):
        """Runs the reference's settle steps at mid-range controls, then zeroes the clock."""
        model, data = physics.model.ptr, physics.data.ptr
        data.ctrl[:] = 0.0
        self.apply_action(physics.data, np.zeros(ACTION_DIM))
        mujoco.mj_step(model, data, SETTLE_STEPS * self.physics_steps_per_control_step)
        data.time = 0.0
        mujoco.mj_forward(model, data)

    def apply_action(self, data, action):
        kernels.hand_apply_action(data, self.layout, action)


class HandManipulateTask(_HandTaskBase):
    """In-hand manipulation of an object to a target position and/or orientation.

    Args:
        object_kind: "block", "egg" or "pen".
        target_position: "random" (offsets of robot-facts B8) or "ignore".
        target_rotation: "z", "parallel" or "xyz".
        distance_threshold: position success radius (block and egg 0.01, pen 0.05).
        reward_type: "sparse" (success - 1) or "dense" (-(10 d_pos + d_rot)).
        ignore_z_rotation: compare only the object's axis (the pen).
        randomize_initial_rotation: start in a random orientation of the target mode.
        relative_control: servo targets relative to the current joint positions.
        touch_sensors: None, "boolean" or "continuous": append the 18 touch readings of the
            palm and finger segments to the observation (61 + 18).
        prop: any free `composer.Entity` as the object (its marker is then a plain sphere).
        goal_rotation: a goal setting's region of goal orientations
            (`tasks.goal_settings.RotationRegion`); None: the task's own distribution.
    """

    def __init__(
        self,
        *,
        object_kind: str,
        target_position: str,
        target_rotation: str,
        distance_threshold: float = 0.01,
        reward_type: str = "sparse",
        ignore_z_rotation: bool = False,
        randomize_initial_rotation: bool = True,
        relative_control: bool = False,
        touch_sensors: str | None = None,
        prop: composer.Entity | None = None,
        episode_length: int = 100,
        goal_rotation: RotationRegion | None = None,
    ):
        if target_position not in ("random", "ignore"):
            raise ValueError(f"target_position must be random or ignore, got {target_position!r}")
        if target_rotation not in ("z", "parallel", "xyz"):
            raise ValueError(f"target_rotation must be z, parallel or xyz, got {target_rotation!r}")
        if prop is not None:
            check_prop(prop, f"hand_{object_kind}")
        if goal_rotation is not None:
            check_rotation_region(goal_rotation, target_rotation)
        self._goal_rotation = goal_rotation
        super().__init__(
            episode_length=episode_length,
            relative_control=relative_control,
            touch_sensors=touch_sensors,
        )
        self._object_kind = object_kind
        self._target_position = target_position
        self._target_rotation = target_rotation
        self._randomize_initial_rotation = randomize_initial_rotation
        self._reference_prop = prop is None
        self._prop = prop if prop is not None else hand_object(object_kind)
        marker = hand_object(object_kind, visual_only=True) if prop is None else TargetMarker()
        self._prop_frame = self._arena.attach(self._prop)
        self._prop_joint = self._prop_frame.add(
            "joint", type="free", name="object_joint", damping=0.01
        )
        self._marker_frame = self._arena.attach(marker)
        self._marker_frame.mocap = True
        rotation = "axis" if ignore_z_rotation else "full"
        reward_fn, success_fn = pose_goal_fns(
            distance_threshold,
            ROTATION_THRESHOLD,
            target_position == "ignore",
            rotation,
            reward_type,
        )
        self._goal_spec = GoalSpec(
            61 + self.touch_dim,
            7,
            ACTION_DIM,
            self.episode_length,
            reward_fn,
            success_fn,
            kernels.HAND_MANIPULATE_FIELDS + kernels.touch_fields(self._touch, self.touch_dim),
            (("object_target_pose", 7),),
            achieved_field="object_pose",
        )

    @property
    def prop(self):
        return self._prop

    def after_compile(self, physics, random_state):
        model = physics.model
        body = int(model.name2id(self._prop_frame.full_identifier, "body"))
        marker_body = int(model.name2id(self._marker_frame.full_identifier, "body"))
        self._layout = kernels.HandManipulateLayout(
            **self._hand_layout(physics),
            object_body=body,
            object_qpos=int(physics.bind(self._prop_joint).qposadr),
            object_dof=int(physics.bind(self._prop_joint).dofadr),
            target_mocap=int(model.body_mocapid[marker_body]),
            marker_offset=MARKER_OFFSET if self._target_position == "ignore" else np.zeros(3),
        )

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        layout = self._layout
        data = physics.data
        for _ in range(20):  # the reference retries until the object stays on the palm
            data.qpos[:] = 0.0
            data.qvel[:] = 0.0
            adr = layout.object_qpos
            data.qpos[adr : adr + 3] = OBJECT_START + random_state.normal(0, OBJECT_START_NOISE, 3)
            if self._object_kind == "pen" and self._reference_prop:
                quat = PEN_START_QUAT
            elif self._randomize_initial_rotation:
                quat = sample_rotation(self._target_rotation, random_state)
            else:
                quat = np.array([1.0, 0.0, 0.0, 0.0])
            data.qpos[adr + 3 : adr + 7] = quat / np.linalg.norm(quat)
            mujoco.mj_forward(physics.model.ptr, data.ptr)
            self._settle(physics)
            if data.qpos[adr + 2] > 0.04:
                break
        else:
            raise composer.EpisodeInitializationError("the object kept falling off the palm")
        data.mocap_pos[layout.target_mocap], data.mocap_quat[layout.target_mocap] = (
            self.sample_goal(physics, random_state)
        )

    def sample_goal(self, physics, random_state):
        """Marker position (goal position + display offset) and goal quaternion."""
        adr = self._layout.object_qpos
        position = physics.data.qpos[adr : adr + 3].copy()
        if self._target_position == "random":
            position = position + random_state.uniform(TARGET_RANGE[:, 0], TARGET_RANGE[:, 1])
        quat = sample_rotation(self._target_rotation, random_state, self._goal_rotation)
        return position + self._layout.marker_offset, quat

    def observe(self, data):
        return kernels.hand_manipulate_observe(data, self.layout)


class HandReachTask(_HandTaskBase):
    """Move the fingertips to five target points (robot-facts B10).

    The goal: the thumb and one random finger each stop REACH_STOP_SHORT before a meeting
    point above the palm; the other tips keep their start positions (with probability
    REACH_KEEP_INITIAL all five do). Observation 63 (+ touch), goal 15, 50-step episodes.

    Args:
        reward_type: "sparse" (-(d > 0.01)) or "dense" (-d), d the 15-D distance.
        distance_threshold: success radius of the 15-D distance.
        relative_control, touch_sensors: as for HandManipulateTask.
    """

    def __init__(
        self,
        *,
        reward_type: str = "sparse",
        distance_threshold: float = REACH_THRESHOLD,
        relative_control: bool = False,
        touch_sensors: str | None = None,
        episode_length: int = 50,
    ):
        super().__init__(
            episode_length=episode_length,
            relative_control=relative_control,
            touch_sensors=touch_sensors,
        )
        colours = [
            (0.9, 0.2, 0.2),
            (0.2, 0.8, 0.2),
            (0.2, 0.4, 0.9),
            (0.9, 0.8, 0.1),
            (0.8, 0.3, 0.9),
        ]
        self._marker_frames = []
        for tip, colour in zip(FINGERTIPS, colours):
            frame = self._arena.attach(
                TargetMarker(radius=0.005, rgba=(*colour, 0.6), name=f"target_{tip}")
            )
            frame.mocap = True
            self._marker_frames.append(frame)
        reward_fn, success_fn = position_goal_fns(distance_threshold, reward_type)
        self._goal_spec = GoalSpec(
            63 + self.touch_dim,
            15,
            ACTION_DIM,
            self.episode_length,
            reward_fn,
            success_fn,
            kernels.HAND_REACH_FIELDS + kernels.touch_fields(self._touch, self.touch_dim),
            (("fingertip_targets", 15),),
            achieved_field="fingertip_pos",
        )
        self._initial_tips = None
        self._palm = None

    def after_compile(self, physics, random_state):
        model = physics.model
        mocaps = [
            int(model.body_mocapid[model.name2id(f.full_identifier, "body")])
            for f in self._marker_frames
        ]
        self._layout = kernels.HandReachLayout(
            **self._hand_layout(physics), target_mocaps=np.array(mocaps)
        )
        # The start pose is fixed: its fingertips and palm are computed once per compile.
        self._set_initial_pose(physics)
        self._initial_tips = physics.data.site_xpos[self._layout.fingertip_sites].copy()
        self._palm = physics.bind(self._hand.palm).xpos.copy()

    def _set_initial_pose(self, physics):
        data = physics.data
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[self._layout.hand_qpos] = REACH_INITIAL_QPOS
        data.ctrl[:] = 0.0
        mujoco.mj_forward(physics.model.ptr, data.ptr)

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        self._set_initial_pose(physics)
        physics.data.mocap_pos[self._layout.target_mocaps] = self.sample_goal(random_state)

    def sample_goal(self, random_state) -> np.ndarray:
        """[5, 3] fingertip targets (FF, MF, RF, LF, TH)."""
        goal = self._initial_tips.copy()
        meeting = self._palm + REACH_MEETING_OFFSET + random_state.normal(0, REACH_MEETING_NOISE, 3)
        finger = random_state.randint(4)  # FF, MF, RF or LF meets the thumb (index 4)
        for tip in (4, finger):
            direction = meeting - goal[tip]
            goal[tip] = meeting - REACH_STOP_SHORT * direction / np.linalg.norm(direction)
        if random_state.uniform() < REACH_KEEP_INITIAL:
            goal = self._initial_tips.copy()
        return goal

    def observe(self, data):
        return kernels.hand_reach_observe(data, self.layout)


def _manipulate(object_kind, target_position, target_rotation, **overrides):
    defaults = dict(
        object_kind=object_kind, target_position=target_position, target_rotation=target_rotation
    )
    if object_kind == "pen":
        defaults.update(
            distance_threshold=0.05, ignore_z_rotation=True, randomize_initial_rotation=False
        )
    defaults.update(overrides)
    return HandManipulateTask(**defaults)


_VARIANTS = {
    "hand_block": ("block", "random", "xyz"),
    "hand_block_rotate_z": ("block", "ignore", "z"),
    "hand_block_rotate_parallel": ("block", "ignore", "parallel"),
    "hand_block_rotate_xyz": ("block", "ignore", "xyz"),
    "hand_egg": ("egg", "random", "xyz"),
    "hand_egg_rotate": ("egg", "ignore", "xyz"),
    "hand_pen": ("pen", "random", "xyz"),
    "hand_pen_rotate": ("pen", "ignore", "xyz"),
}

registry.register("hand_reach", "hand", "reach")(HandReachTask)

for _name, _args in _VARIANTS.items():
    registry.register(_name, "hand", "manipulate", settings=HandManipulateTask)(
        lambda _args=_args, **kwargs: _manipulate(*_args, **kwargs)
    )
