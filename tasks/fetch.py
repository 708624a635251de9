"""The Fetch tasks: one FetchTask configured by a workspace and flags.

`fetch_reach`, `fetch_push`, `fetch_slide` and `fetch_pick_and_place` re-specify the OpenAI
robotics tasks (robot-facts A4-A9) on the project's own MJCF. The per-step logic lives in
`tasks.common.kernels` and is shared with `tasks.batched.BatchedGoalEnv`.
"""

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np
from dm_control import composer

from tasks.base import GoalTask
from tasks.common import kernels, registry
from tasks.common.goals import GoalSpec, position_goal_fns
from tasks.entities.arenas import TableArena
from tasks.entities.props import Block, Puck, TargetMarker, check_prop
from tasks.entities.robots import Fetch

# Mocap weld between the gripper and its target (robot-facts A2).
WELD_SOLREF = (0.02, 1.0)
WELD_SOLIMP = (0.9, 0.95, 0.001)
# Physics steps used once per compiled model to pull the arm into its start pose and let the
# object come to rest on the table (3 s of simulated time; the weld settles in under 1 s).
SETTLE_STEPS = 1500
# The grip site is 2 cm below the gripper link's origin when the gripper points down.
GRIP_SITE_BELOW_GRIPPER = 0.02
ACTION_DIM = 4


@dataclasses.dataclass(frozen=True)
class FetchWorkspace:
    """Where the robot, table and start pose are.

    Attributes:
        base_pos: world position of the robot base.
        gripper_start: world position of the grip site at the start of every episode.
        arm_guess: 7 arm joint angles near the start pose, the starting point of the settle.
        table_pos, table_size, table_friction: the table box (centre, half sizes, friction).
        floor_pos, floor_size: the floor plane.
    """

    base_pos: tuple[float, float, float]
    gripper_start: tuple[float, float, float]
    arm_guess: tuple[float, ...]
    table_pos: tuple[float, float, float] = (1.3, 0.75, 0.2)
    table_size: tuple[float, float, float] = (0.25, 0.35, 0.2)
    table_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    floor_pos: tuple[float, float, float] = (0.8, 0.75, 0.0)
    floor_size: tuple[float, float, float] = (0.85, 0.7, 1.0)


# Settled arm angles of the reference set-up (robot-facts A4) as the settle's starting point.
_ARM_HIGH = (0.0097, -0.8257, -0.0031, 1.4441, 0.0026, 0.953, 0.0059)
_ARM_LOW = (0.0117, -0.5807, -0.0046, 1.4222, 0.0014, 0.6903, 0.0073)

# Reach and pick-and-place start with the grip 13.5 cm above the table (robot-facts A5).
HIGH_WORKSPACE = FetchWorkspace(
    base_pos=(0.6919, 0.7441, 0.0), gripper_start=(1.3419, 0.7491, 0.5347), arm_guess=_ARM_HIGH
)
# Push starts low, with the finger tips 6.5 mm clear of the table (the reference presses them
# into the table instead; robot-facts A5 recommends a clean start).
PUSH_WORKSPACE = FetchWorkspace(
    base_pos=(0.6919, 0.7441, 0.0), gripper_start=(1.3419, 0.7491, 0.425), arm_guess=_ARM_LOW
)
# Slide: robot moved back, a long low-friction table (robot-facts A7).
SLIDE_WORKSPACE = FetchWorkspace(
    base_pos=(0.3369, 0.7441, 0.0),
    gripper_start=(1.0, 0.7491, 0.425),
    arm_guess=_ARM_LOW,
    table_pos=(1.32441906, 0.75018422, 0.2),
    table_size=(0.625, 0.45, 0.2),
    table_friction=(0.1, 0.005, 0.0001),
    floor_pos=(1.0, 0.75, 0.0),
    floor_size=(1.05, 0.7, 1.0),
)


class FetchTask(GoalTask):
    """Fetch reaching and object manipulation with a goal position.

    Args:
        workspace: robot, table and start-pose placement.
        has_object: whether a free object is on the table (the goal is then for the object).
        block_gripper: keep the fingers closed and ignore action[3].
        target_in_the_air: half of the object goals are lifted by up to `max_air_height`.
        target_offset: constant offset added to every goal (slide: 0.4 m along x).
        obj_range: half-width of the square around the gripper where the object starts.
        target_range: half-width of the cube around the gripper where goals are sampled.
        distance_threshold: success radius (m).
        reward_type: "sparse" (-1/0) or "dense" (-distance).
        prop: the object; any free `composer.Entity` (default: the reference block).
        episode_length: control steps per episode.
        min_object_distance: the object starts at least this far (xy) from the gripper.
        air_probability: chance that an object goal is lifted when `target_in_the_air`.
        max_air_height: largest lift of an object goal above the table (m).
        control_timestep, physics_timestep: 0.04 s and 0.002 s: 20 substeps, 25 Hz.
    """

    def __init__(
        self,
        workspace: FetchWorkspace,
        *,
        has_object: bool,
        block_gripper: bool,
        target_in_the_air: bool,
        target_offset: Sequence[float] = (0.0, 0.0, 0.0),
        obj_range: float = 0.15,
        target_range: float = 0.15,
        distance_threshold: float = 0.05,
        reward_type: str = "sparse",
        prop: composer.Entity | None = None,
        episode_length: int = 50,
        min_object_distance: float = 0.1,
        air_probability: float = 0.5,
        max_air_height: float = 0.45,
        control_timestep: float = 0.04,
        physics_timestep: float = 0.002,
    ):
        target_offset = np.asarray(target_offset, dtype=np.float64)
        if target_offset.shape != (3,) or not np.isfinite(target_offset).all():
            raise ValueError(f"target_offset must be 3 finite numbers, got {target_offset}")
        for field, value in (
            ("obj_range", obj_range),
            ("target_range", target_range),
            ("max_air_height", max_air_height),
            ("min_object_distance", min_object_distance),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{field} must be a finite non-negative number, got {value}")
        if not 0.0 <= air_probability <= 1.0:
            raise ValueError(f"air_probability must be in [0, 1], got {air_probability}")
        if has_object and min_object_distance >= obj_range * np.sqrt(2):
            raise ValueError(
                f"min_object_distance {min_object_distance} cannot be met within obj_range "
                f"{obj_range}"
            )
        if prop is not None and not has_object:
            raise ValueError("prop= was given to a task without an object (has_object=False)")
        if prop is not None:
            check_prop(prop, "the Fetch task")

        self._workspace = workspace
        self._block_gripper = block_gripper
        self._target_in_the_air = target_in_the_air
        self._target_offset = target_offset
        self._obj_range = float(obj_range)
        self._target_range = float(target_range)
        self._min_object_distance = float(min_object_distance)
        self._air_probability = float(air_probability)
        self._max_air_height = float(max_air_height)
        reward_fn, success_fn = position_goal_fns(distance_threshold, reward_type)
        self._distance_threshold = float(distance_threshold)
        self._reward_type = reward_type

        self._arena = TableArena(
            table_pos=workspace.table_pos,
            table_size=workspace.table_size,
            table_friction=workspace.table_friction,
            floor_pos=workspace.floor_pos,
            floor_size=workspace.floor_size,
        )
        root = self._arena.mjcf_model
        self._robot = Fetch()
        self._arena.attach(self._robot).pos = list(workspace.base_pos)

        # A mocap body must be a child of the world body, so it lives in the arena (the root
        # model) and so does its weld (DESIGN.md, known pitfalls).
        self._gripper_mocap = root.worldbody.add("body", name="gripper_mocap", mocap=True)
        self._gripper_mocap.add(
            "geom",
            type="box",
            size=[0.005] * 3,
            rgba=[1, 0, 0, 0.5],
            contype=0,
            conaffinity=0,
            group=5,
            mass=1e-6,
        )
        # relpose = identity: the weld holds the gripper link exactly at the mocap pose.
        root.equality.add(
            "weld",
            name="gripper_weld",
            body1=self._gripper_mocap,
            body2=self._robot.gripper_body,
            relpose=[0, 0, 0, 1, 0, 0, 0],
            solref=list(WELD_SOLREF),
            solimp=list(WELD_SOLIMP),
        )

        self._target = TargetMarker()
        self._target_frame = self._arena.attach(self._target)
        self._target_frame.mocap = True

        self._prop = None
        if has_object:
            self._prop = prop if prop is not None else Block()
            self._prop_frame = self._arena.attach(self._prop)
            # Free joint with the reference's small damping (robot-facts A7).
            self._prop_joint = self._prop_frame.add(
                "joint", type="free", name="object_joint", damping=0.01
            )
            self._object_linvel = root.sensor.add(
                "framelinvel", name="object_linvel", objtype="xbody", objname=self._prop_frame
            )
            self._object_angvel = root.sensor.add(
                "frameangvel", name="object_angvel", objtype="xbody", objname=self._prop_frame
            )

        self._init_goal_task(
            episode_length=episode_length,
            control_timestep=control_timestep,
            physics_timestep=physics_timestep,
        )
        self._goal_spec = GoalSpec(
            observation_dim=25 if has_object else 10,
            goal_dim=3,
            action_dim=ACTION_DIM,
            episode_length=self.episode_length,
            reward_fn=reward_fn,
            success_fn=success_fn,
            observation_fields=(
                kernels.FETCH_OBJECT_FIELDS if has_object else kernels.FETCH_REACH_FIELDS
            ),
            goal_fields=(("object_target", 3),) if has_object else (("grip_target", 3),),
            achieved_field="object_pos" if has_object else "grip_pos",
        )
        self._layout = None

    # --- properties ----------------------------------------------------------------------

    @property
    def root_entity(self):
        return self._arena

    @property
    def arena(self) -> TableArena:
        return self._arena

    @property
    def robot(self) -> Fetch:
        return self._robot

    @property
    def prop(self):
        return self._prop

    @property
    def video_camera(self) -> str:
        return "close"

    @property
    def goal_spec(self) -> GoalSpec:
        return self._goal_spec

    @property
    def layout(self) -> kernels.FetchLayout:
        if self._layout is None:
            raise RuntimeError("the task's layout exists once its physics is compiled")
        return self._layout

    @property
    def initial_gripper_xpos(self) -> np.ndarray:
        """The grip site's position at the start of every episode (after the settle)."""
        return self._start["grip"].copy()

    @property
    def object_rest_height(self) -> float:
        """Height of the object's frame when it rests on the table (the goal height)."""
        return float(self._start["object_z"])

    # --- compile-time set-up --------------------------------------------------------------

    def after_compile(self, physics, random_state):
        model = physics.model

        def sensor_adr(sensor):
            return int(model.sensor_adr[physics.bind(sensor).element_id])

        def mocap_id(body):
            # Mocap bodies bind under composer's 'mocap_body' namespace; look them up by name.
            return int(model.body_mocapid[model.name2id(body.full_identifier, "body")])

        joints = [physics.bind(j) for j in self._robot.finger_joints]
        has_object = self._prop is not None
        self._layout = kernels.FetchLayout(
            gripper_body=int(physics.bind(self._robot.gripper_body).element_id),
            gripper_mocap=mocap_id(self._gripper_mocap),
            target_mocap=mocap_id(self._target_frame),
            grip_site=int(physics.bind(self._robot.grip_site).element_id),
            finger_qpos=tuple(int(j.qposadr) for j in joints),
            finger_dof=tuple(int(j.dofadr) for j in joints),
            finger_actuators=tuple(
                int(physics.bind(a).element_id) for a in self._robot.finger_actuators
            ),
            grip_linvel=sensor_adr(self._robot.grip_linvel_sensor),
            object_body=int(model.name2id(self._prop_frame.full_identifier, "body"))
            if has_object
            else -1,
            object_linvel=sensor_adr(self._object_linvel) if has_object else -1,
            object_angvel=sensor_adr(self._object_angvel) if has_object else -1,
            block_gripper=self._block_gripper,
            control_timestep=self.control_timestep,
        )
        self._object_qposadr = int(physics.bind(self._prop_joint).qposadr) if has_object else -1
        self._start = self._settle(physics)

    def _settle(self, physics):
        """Pulls the arm into the start pose and rests the object, once per compiled model."""
        model = physics.model.ptr
        data = mujoco.MjData(model)
        layout = self._layout
        for joint, angle in zip(self._robot.arm_joints, self._workspace.arm_guess):
            data.qpos[int(physics.bind(joint).qposadr)] = angle
        gripper_target = np.array(self._workspace.gripper_start, dtype=np.float64)
        gripper_target[2] += GRIP_SITE_BELOW_GRIPPER
        data.mocap_pos[layout.gripper_mocap] = gripper_target
        data.mocap_quat[layout.gripper_mocap] = kernels.GRIPPER_DOWN_QUAT
        data.mocap_pos[layout.target_mocap] = gripper_target
        if self._prop is not None:
            # Drop the object from just above the table, well clear of the gripper.
            body = layout.object_body
            # check_prop made sure the object has a geom that collides: rest it on those.
            colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
            in_object = (model.body_rootid[model.geom_bodyid] == body) & colliding
            radius = float(np.max(model.geom_rbound[in_object]))
            adr = self._object_qposadr
            data.qpos[adr : adr + 3] = (
                gripper_target[0],
                gripper_target[1] + 0.25,
                self._arena.table_top + radius + 0.002,
            )
            data.qpos[adr + 3 : adr + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data, SETTLE_STEPS)
        mujoco.mj_forward(model, data)
        start = {
            "qpos": data.qpos.copy(),
            "gripper_pos": data.xpos[layout.gripper_body].copy(),
            "gripper_quat": data.xquat[layout.gripper_body].copy(),
            "grip": data.site_xpos[layout.grip_site].copy(),
        }
        if self._prop is not None:
            start["object_z"] = float(data.xpos[layout.object_body, 2])
            start["object_quat"] = data.xquat[layout.object_body].copy()
        else:
            start["object_z"] = float(start["grip"][2])
        return start

    # --- episodes ------------------------------------------------------------------------

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        layout = self._layout
        data = physics.data
        data.qpos[:] = self._start["qpos"]
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        data.mocap_pos[layout.gripper_mocap] = self._start["gripper_pos"]
        data.mocap_quat[layout.gripper_mocap] = self._start["gripper_quat"]
        grip = self._start["grip"]
        if self._prop is not None:
            while True:
                offset = random_state.uniform(-self._obj_range, self._obj_range, size=2)
                if np.linalg.norm(offset) >= self._min_object_distance:
                    break
            adr = self._object_qposadr
            data.qpos[adr : adr + 2] = grip[:2] + offset
            data.qpos[adr + 2] = self._start["object_z"]
            data.qpos[adr + 3 : adr + 7] = self._start["object_quat"]
        data.mocap_pos[layout.target_mocap] = self.sample_goal(random_state)

    def sample_goal(self, random_state) -> np.ndarray:
        """Draws a goal position (robot-facts A8) with composer's `random_state`."""
        goal = self._start["grip"] + random_state.uniform(
            -self._target_range, self._target_range, size=3
        )
        goal = goal + self._target_offset
        if self._prop is not None:
            goal[2] = self._start["object_z"]
            if self._target_in_the_air and random_state.uniform() < self._air_probability:
                goal[2] += random_state.uniform(0.0, self._max_air_height)
        return goal

    # --- per-step logic (shared with BatchedGoalEnv) -------------------------------------

    def apply_action(self, data, action):
        kernels.fetch_apply_action(data, self.layout, action)

    def observe(self, data):
        return kernels.fetch_observe(data, self.layout)


def _make(workspace, defaults, kwargs):
    config = dict(defaults)
    config.update(kwargs)
    return FetchTask(workspace, **config)


@registry.register("fetch_reach", "fetch", settings=FetchTask)
def fetch_reach(**kwargs) -> FetchTask:
    """Move the grip to a point in the air (10-D observation)."""
    defaults = dict(has_object=False, block_gripper=True, target_in_the_air=True)
    return _make(HIGH_WORKSPACE, defaults, kwargs)


@registry.register("fetch_push", "fetch", "object", settings=FetchTask)
def fetch_push(**kwargs) -> FetchTask:
    """Push a block to a goal on the table with closed fingers."""
    defaults = dict(has_object=True, block_gripper=True, target_in_the_air=False)
    return _make(PUSH_WORKSPACE, defaults, kwargs)


@registry.register("fetch_slide", "fetch", "object", settings=FetchTask)
def fetch_slide(**kwargs) -> FetchTask:
    """Hit a puck so it slides to a goal beyond the arm's reach on a low-friction table."""
    defaults = dict(
        has_object=True,
        block_gripper=True,
        target_in_the_air=False,
        target_offset=(0.4, 0.0, 0.0),
        obj_range=0.1,
        target_range=0.3,
        prop=None,
    )
    config = dict(defaults, **kwargs)
    if config["prop"] is None:
        config["prop"] = Puck()
    return _make(SLIDE_WORKSPACE, config, {})


@registry.register("fetch_pick_and_place", "fetch", "object", settings=FetchTask)
def fetch_pick_and_place(**kwargs) -> FetchTask:
    """Grasp a block and carry it to a goal on the table or up to 45 cm above it."""
    defaults = dict(has_object=True, block_gripper=False, target_in_the_air=True)
    return _make(HIGH_WORKSPACE, defaults, kwargs)
