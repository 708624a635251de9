"""Scripted controllers for the Fetch tasks: physics checks and demonstrations.

Each controller is a stateless function of one observation: it reads the grip, object and goal
positions from the Fetch observation layout (tasks/common/kernels.py) and returns a 4-D action
in [-1, 1]. `scripted_policy(name)` gives a policy that also accepts `[B, ...]` batches.
"""

from collections.abc import Callable

import numpy as np

from tasks.adapter import GoalObservation

# Observation slices (robot-facts A9).
GRIP = slice(0, 3)
OBJECT = slice(3, 6)
FINGERS = slice(9, 11)
OBJECT_VELP = slice(14, 17)  # relative to the grip, per step
GRIP_VELP = slice(20, 23)

# Gain from a position error (m) to an action: half the error is closed per 25 Hz step at
# full scale (one action unit moves the target 5 cm).
GAIN = 10.0
# The grip stands this far behind the object's centre before pushing (block half 2.5 cm +
# closed-finger half thickness 1.35 cm + 1.15 cm clearance; more would leave far pushes out of
# the arm's reach).
PUSH_STANDOFF = 0.05
# Grip height above the object's centre for moving over it: the finger tips hang 1.85 cm
# below the grip, so this keeps them 1.65 cm above a 5 cm block.
CLEARANCE = 0.06


def _move(grip, target, limit=1.0):
    return np.clip(GAIN * (target - grip), -limit, limit)


def _push_direction(object_pos, goal):
    delta = (goal - object_pos)[:2]
    norm = np.linalg.norm(delta)
    return (delta / norm if norm > 1e-6 else np.array([1.0, 0.0])), norm


def reach(observation, achieved_goal, desired_goal) -> np.ndarray:
    """Moves the grip straight to the goal."""
    action = np.zeros(4)
    action[:3] = _move(observation[GRIP], desired_goal)
    return action


def _behind_and_push(observation, desired_goal, push_speed, standoff):
    """Shared approach for push and slide: get behind the object, descend, push toward goal."""
    grip, obj = observation[GRIP], observation[OBJECT]
    direction, distance = _push_direction(obj, desired_goal)
    action = np.zeros(4)
    if distance < 0.015:
        return action  # there: hold still
    behind = obj[:2] - direction * standoff
    offset = grip[:2] - behind
    along = float(offset @ direction)
    across = float(abs(offset[0] * direction[1] - offset[1] * direction[0]))
    low = grip[2] < obj[2] + 0.02
    if low and across < 0.015 and -0.02 < along < standoff:
        # Aligned behind the object: push along the line through it to the goal; the target
        # sits on that line, so lateral drift is corrected while pushing.
        target = np.append(behind + direction * (along + push_speed), obj[2])
        action[:3] = _move(grip, target)
        return action
    near = np.linalg.norm(grip[:2] - obj[:2]) < standoff + 0.04
    if near and grip[2] < obj[2] + CLEARANCE - 0.01 and np.linalg.norm(offset) > 0.015:
        action[:3] = _move(grip, grip + np.array([0.0, 0.0, 0.1]))  # lift clear first
        return action
    if np.linalg.norm(offset) > 0.01:
        target = np.append(behind, max(grip[2], obj[2] + CLEARANCE))
    else:
        target = np.append(behind, obj[2])
    action[:3] = _move(grip, target)
    return action


def push(observation, achieved_goal, desired_goal) -> np.ndarray:
    """Pushes the object to the goal with the closed fingers."""
    return _behind_and_push(observation, desired_goal, push_speed=0.03, standoff=PUSH_STANDOFF)


def slide(observation, achieved_goal, desired_goal) -> np.ndarray:
    """Strikes the puck toward the goal with a speed for the friction, then stands back.

    A puck on the 0.1-friction table decelerates at about mu * g = 1 m/s^2, so reaching a goal
    D metres away needs a release speed near sqrt(2 * mu * g * D).
    """
    grip, obj = observation[GRIP], observation[OBJECT]
    puck_velocity = (observation[OBJECT_VELP] + observation[GRIP_VELP]) / 0.04
    if np.linalg.norm(puck_velocity[:2]) > 0.15:
        return np.zeros(4)  # released: let it slide
    direction, distance = _push_direction(obj, desired_goal)
    speed = np.sqrt(2 * 0.1 * 9.81 * distance)  # m/s
    step = speed * 0.04  # metres per control step
    action = _behind_and_push(observation, desired_goal, push_speed=step, standoff=0.07)
    near = np.linalg.norm(grip[:2] - obj[:2]) < 0.08
    if near and grip[2] < obj[2] + 0.02:
        # During the strike, command the speed directly along the push line.
        action[:2] = np.clip(direction * step / 0.05 * 1.6, -1, 1)
    return action


def pick_and_place(observation, achieved_goal, desired_goal) -> np.ndarray:
    """Approaches with open fingers, descends, grasps, lifts and carries to the goal."""
    grip, obj, fingers = observation[GRIP], observation[OBJECT], observation[FINGERS]
    relative = obj - grip
    action = np.zeros(4)
    opening = float(np.mean(fingers))
    holding = np.linalg.norm(relative) < 0.02 and opening < 0.03
    if holding:
        action[:3] = _move(grip, desired_goal)
        action[3] = -1.0
        return action
    if np.linalg.norm(relative[:2]) > 0.01:
        target = obj + np.array([0.0, 0.0, CLEARANCE])
        if np.linalg.norm(relative[:2]) < 0.03:
            target[2] = max(obj[2] + 0.005, grip[2] - 0.02)
        action[:3] = _move(grip, target)
        action[3] = 1.0
        return action
    if relative[2] < -0.005:
        action[:3] = _move(grip, obj)
        action[3] = 1.0 if opening < 0.045 and relative[2] < -0.02 else 0.5
        return action
    action[3] = -1.0  # at the object: close
    return action


CONTROLLERS: dict[str, Callable] = {
    "fetch_reach": reach,
    "fetch_push": push,
    "fetch_slide": slide,
    "fetch_pick_and_place": pick_and_place,
}


def scripted_policy(task_name: str) -> Callable[[GoalObservation], np.ndarray]:
    """The scripted controller of a task as `policy(GoalObservation) -> action`.

    The observation may carry leading batch axes; the action then has them too.

    Raises:
        ValueError: no scripted controller exists for the task.
    """
    if task_name not in CONTROLLERS:
        raise ValueError(
            f"no scripted controller for {task_name!r}; available: {', '.join(CONTROLLERS)}"
        )
    controller = CONTROLLERS[task_name]

    def policy(goal_observation: GoalObservation) -> np.ndarray:
        observation, achieved, desired = (np.asarray(x, np.float64) for x in goal_observation)
        if observation.ndim == 1:
            return controller(observation, achieved, desired)
        flat = [x.reshape(-1, x.shape[-1]) for x in (observation, achieved, desired)]
        actions = np.stack([controller(*row) for row in zip(*flat)])
        return actions.reshape(observation.shape[:-1] + (4,))

    return policy
