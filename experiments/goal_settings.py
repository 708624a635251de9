"""The goal settings of the tasks (the strata of the goal-transfer studies):
`python -m experiments.goal_settings fetch_push [--plot docs/images/goal_settings.png]`.

Prints one line per setting of a task (its name, its goal region, what it is); `--plot` also
draws the goals each Fetch setting draws (top view) to a PNG. A task without goal settings is
an error naming the tasks that have them.
"""

import dataclasses
import pathlib

import numpy as np
import tyro

from experiments import cli


@dataclasses.dataclass(frozen=True, kw_only=True)
class GoalSettingsConfig:
    """Which task's goal settings to list."""

    task: tyro.conf.Positional[str] = "fetch_reach"
    """A task with goal settings."""
    plot: pathlib.Path | None = None
    """Also draw the goal regions of the Fetch tasks (top view) to this PNG."""


def main(config: GoalSettingsConfig) -> str:
    from tasks import goal_settings

    known = goal_settings.SETTINGS
    if config.task not in known:
        raise ValueError(
            f"task {config.task!r} has no goal settings; these have: {', '.join(sorted(known))}"
        )
    lines = [f"{config.task}:"] + [
        f"  {s.name:<18}"
        + (
            f" offset {s.target_offset}, half-width {s.target_range} m"
            if s.target_offset is not None
            else ""
        )
        + (f", lifted with p {s.air_probability}" if s.air_probability is not None else "")
        + f": {s.description}"
        for s in known[config.task]
    ]
    if config.plot is not None:
        lines.append(f"wrote {plot_settings(config.plot)}")
    text = "\n".join(lines)
    print(text)
    return text


def plot_settings(path: pathlib.Path, samples: int = 300) -> pathlib.Path:
    """Draws the goals each setting draws (top view, relative to the gripper's start), one
    panel per task, over the standard region; the goals come from the tasks themselves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import tasks
    from tasks import goal_settings

    task_names = [task for task in goal_settings.SETTINGS if task.startswith("fetch_")]
    figure, axes = plt.subplots(1, len(task_names), figsize=(4.2 * len(task_names), 4.4))
    for axis, task in zip(axes, task_names):
        for index, setting in enumerate(goal_settings.SETTINGS[task]):
            env = tasks.load(task, seed=index, **setting.task_kwargs())
            env.reset()
            grip = env.task.initial_gripper_xpos
            goals = np.stack(
                [env.task.sample_goal(env.random_state) - grip for _ in range(samples)]
            )
            lifted = goals[:, 2] > goals[:, 2].min() + 1e-3 if env.task.prop is not None else None
            axis.scatter(
                goals[:, 1], goals[:, 0], s=4, alpha=0.5, color=f"C{index}", label=setting.name
            )
            if lifted is not None and lifted.any():
                axis.scatter(
                    goals[lifted, 1], goals[lifted, 0], s=10, facecolors="none", color=f"C{index}"
                )
        axis.add_patch(
            plt.Rectangle((-0.15, -0.15), 0.3, 0.3, fill=False, ls="--", color="k", lw=1)
        )
        axis.set_title(task)
        axis.set_xlabel("y from the gripper's start (m), + left")
        axis.set_ylabel("x from the gripper's start (m), + away from the robot")
        axis.set_xlim(0.2, -0.2)  # the robot's left on the left, as seen from behind it
        axis.set_ylim(-0.2, 0.2)
        axis.set_aspect("equal")
        axis.legend(fontsize=7, loc="upper right", markerscale=3)
    figure.suptitle("Goal settings (top view; dashed: the standard region; rings: lifted goals)")
    figure.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


if __name__ == "__main__":
    cli.run(main, GoalSettingsConfig)
