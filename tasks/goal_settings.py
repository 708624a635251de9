"""Named goal settings of the Fetch and Shadow Hand tasks: distinct goal distributions inside
what the robot can reach.

Fetch:

A goal setting is a set of task options (`target_offset`, `target_range`, and for lifted goals
`air_probability`): the task draws its goals from the cube of half-width `target_range` (m)
centred `target_offset` from the gripper's start, and an object goal is lifted (up to 45 cm)
with probability `air_probability`. The standard region is the task's own (offset 0, half-width
0.15 m: a 30 cm square in x and y); the settings are its four quadrants (15 cm squares) and one
fifth region per task. x points away from the robot ("far"), y to the robot's left ("left").

    tasks.load("fetch_push", **goal_settings.task_kwargs("fetch_push", "far_left"))

Hand (the rotate tasks): a goal setting is a `RotationRegion` of the goal orientation
(`goal_rotation`): a range of target yaw for rotate_z, the faces that may point up for
rotate_parallel, a cone of the object's axis for rotate_xyz, the egg and the pen. The start
orientation stays the task's own.
"""

import dataclasses
import difflib
import math

# Half-width of a quadrant: half of the standard 0.15 m (robot-facts A8).
_QUADRANT = 0.075


@dataclasses.dataclass(frozen=True)
class GoalSetting:
    """One goal distribution of a task.

    Attributes:
        name: the setting's name (`--goal-setting NAME`).
        description: what it is, in a line.
        target_offset: (x, y, z) centre of the goal cube from the gripper's start (m).
        target_range: half-width of the goal cube (m).
        air_probability: object tasks that lift goals: the chance a goal is lifted (None: the
            task's own, 0.5 for pick-and-place).
    """

    name: str
    description: str
    target_offset: tuple[float, float, float] | None = None
    target_range: float | None = None
    air_probability: float | None = None
    goal_rotation: "RotationRegion | None" = None

    def task_kwargs(self) -> dict:
        """The `tasks.load` options of this setting."""
        kwargs = {}
        if self.target_offset is not None:
            kwargs["target_offset"] = self.target_offset
            kwargs["target_range"] = self.target_range
        if self.air_probability is not None:
            kwargs["air_probability"] = self.air_probability
        if self.goal_rotation is not None:
            kwargs["goal_rotation"] = self.goal_rotation
        return kwargs


@dataclasses.dataclass(frozen=True)
class RotationRegion:
    """Where a hand task's goal orientations lie.

    Attributes:
        yaw_range: (low, high) rad of the turn about the vertical axis (rotate_z; the z turn of
            rotate_parallel).
        up_faces: rotate_parallel: the cube faces that may point up, of "+x", "-x", "+y", "-y",
            "+z", "-z" (object frame); None: all six.
        cone_axis: rotate_xyz, egg, pen: the goal's rotated object z axis lies within
            `cone_angle` rad of this world direction (None: anywhere).
        cone_angle: the cone's half-angle (rad).
    """

    yaw_range: tuple[float, float] = (-math.pi, math.pi)
    up_faces: tuple[str, ...] | None = None
    cone_axis: tuple[float, float, float] | None = None
    cone_angle: float = math.pi


FACES = ("+x", "-x", "+y", "-y", "+z", "-z")


def _quadrants(what: str) -> list[GoalSetting]:
    return [
        GoalSetting(
            f"{x_name}_{y_name}",
            f"{what} in the {x_name} {y_name} quadrant of the standard region (15 cm square)",
            (x * _QUADRANT, y * _QUADRANT, 0.0),
            _QUADRANT,
        )
        for x_name, x in (("far", 1), ("near", -1))
        for y_name, y in (("left", 1), ("right", -1))
    ]


SETTINGS: dict[str, tuple[GoalSetting, ...]] = {
    "fetch_reach": (
        *_quadrants("grip targets (z within 7.5 cm of the start height)"),
        GoalSetting(
            "raised",
            "grip targets 5-15 cm above the start height, over a central 10 cm square",
            (0.0, 0.0, 0.1),
            0.05,
        ),
    ),
    "fetch_push": (
        *_quadrants("block goals on the table"),
        GoalSetting(
            "centre",
            "block goals on the table within a central 10 cm square",
            (0.0, 0.0, 0.0),
            0.05,
        ),
    ),
    "fetch_pick_and_place": (
        *_quadrants("block goals (half lifted, as the task's own)"),
        GoalSetting(
            "raised",
            "block goals always lifted (0-45 cm) over a central 15 cm square",
            (0.0, 0.0, 0.0),
            _QUADRANT,
            air_probability=1.0,
        ),
    ),
}


def _yaws(what: str) -> list[GoalSetting]:
    """The four quarters of target yaw (90 deg each, centred front, left, back, right) and a
    narrow 30 deg range about the front."""
    centres = {"yaw_front": 0.0, "yaw_left": 90.0, "yaw_back": 180.0, "yaw_right": -90.0}
    out = [
        GoalSetting(
            name,
            f"{what} turned {centre - 45:+.0f} to {centre + 45:+.0f} deg about the vertical",
            goal_rotation=RotationRegion(
                yaw_range=(math.radians(centre - 45), math.radians(centre + 45))
            ),
        )
        for name, centre in centres.items()
    ]
    narrow = RotationRegion(yaw_range=(math.radians(-15), math.radians(15)))
    out.append(GoalSetting("yaw_narrow", f"{what} turned -15 to +15 deg", goal_rotation=narrow))
    return out


def _faces(what: str) -> list[GoalSetting]:
    """Which cube face points up (any yaw), and all faces within +-45 deg of yaw."""
    subsets = {
        "top_up": ("+z",),
        "bottom_up": ("-z",),
        "x_face_up": ("+x", "-x"),
        "y_face_up": ("+y", "-y"),
    }
    out = [
        GoalSetting(
            name,
            f"{what} with its {' or '.join(faces)} face up, any yaw",
            goal_rotation=RotationRegion(up_faces=faces),
        )
        for name, faces in subsets.items()
    ]
    narrow = RotationRegion(yaw_range=(math.radians(-45), math.radians(45)))
    out.append(
        GoalSetting(
            "any_face_yaw_front", f"{what}, any face up, yaw within 45 deg", goal_rotation=narrow
        )
    )
    return out


def _cones(what: str) -> list[GoalSetting]:
    """Five cones of 45 deg half-angle for the object's axis: up, and tilted 60 deg toward the
    four horizontal directions."""
    tilt, half = math.radians(60), math.radians(45)
    directions = {
        "up": (0.0, 0.0, 1.0),
        "tilt_far": (math.sin(tilt), 0.0, math.cos(tilt)),
        "tilt_near": (-math.sin(tilt), 0.0, math.cos(tilt)),
        "tilt_left": (0.0, math.sin(tilt), math.cos(tilt)),
        "tilt_right": (0.0, -math.sin(tilt), math.cos(tilt)),
    }
    return [
        GoalSetting(
            name,
            f"{what} axis within 45 deg of "
            + ("vertical" if name == "up" else f"{name.replace('_', ' ')} (60 deg off vertical)"),
            goal_rotation=RotationRegion(cone_axis=axis, cone_angle=half),
        )
        for name, axis in directions.items()
    ]


SETTINGS.update(
    {
        "hand_block_rotate_z": tuple(_yaws("block goals")),
        "hand_block_rotate_parallel": tuple(_faces("block goals")),
        "hand_block_rotate_xyz": tuple(_cones("block goals: the block's z")),
        "hand_egg_rotate": tuple(_cones("egg goals: the egg's z")),
        "hand_pen_rotate": tuple(_cones("pen goals: the pen's (long) z")),
    }
)


def names(task: str) -> tuple[str, ...]:
    """The goal settings of `task`, in their study order (empty for tasks without any)."""
    return tuple(setting.name for setting in SETTINGS.get(task, ()))


def get(task: str, name: str) -> GoalSetting:
    """The goal setting `name` of `task`.

    Raises:
        ValueError: the task has no goal settings, or an unknown name (listing the known ones).
    """
    if task not in SETTINGS:
        raise ValueError(
            f"task {task!r} has no named goal settings; tasks with them: {sorted(SETTINGS)}"
        )
    for setting in SETTINGS[task]:
        if setting.name == name:
            return setting
    close = difflib.get_close_matches(name, names(task), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise ValueError(
        f"unknown goal setting {name!r} of {task}{hint}; known: {', '.join(names(task))}"
    )


def task_kwargs(task: str, name: str) -> dict:
    """The `tasks.load` options of goal setting `name` of `task` (see `get`)."""
    return get(task, name).task_kwargs()
