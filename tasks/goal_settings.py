"""Named goal settings of the Fetch tasks: distinct goal distributions inside the robot's reach.

A goal setting is a set of task options (`target_offset`, `target_range`, and for lifted goals
`air_probability`): the task draws its goals from the cube of half-width `target_range` (m)
centred `target_offset` from the gripper's start, and an object goal is lifted (up to 45 cm)
with probability `air_probability`. The standard region is the task's own (offset 0, half-width
0.15 m: a 30 cm square in x and y); the settings are its four quadrants (15 cm squares) and one
fifth region per task. x points away from the robot ("far"), y to the robot's left ("left").

    tasks.load("fetch_push", **goal_settings.task_kwargs("fetch_push", "far_left"))
"""

import dataclasses
import difflib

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
    target_offset: tuple[float, float, float]
    target_range: float
    air_probability: float | None = None

    def task_kwargs(self) -> dict:
        """The `tasks.load` options of this setting."""
        kwargs = {"target_offset": self.target_offset, "target_range": self.target_range}
        if self.air_probability is not None:
            kwargs["air_probability"] = self.air_probability
        return kwargs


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
