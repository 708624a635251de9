"""Renders episodes of a task off-screen to an MP4 (and a PNG frame).

python -m experiments.render --task fetch_pick_and_place --policy scripted --video pnp.mp4

`record` is the one way a video is made: by this module, by `experiments.train` (the final
policy's) and by `experiments.evaluate` (a saved policy's).
"""

import dataclasses
import pathlib
from typing import Literal

import numpy as np

import tasks  # sets MUJOCO_GL=egl unless set, before dm_control loads
from experiments import cli
from experiments.rendering import check_rendering, write_png, write_video
from tasks.adapter import GoalEnv


@dataclasses.dataclass(frozen=True, kw_only=True)
class RenderConfig:
    """Settings of a rendering run."""

    task: str = "fetch_reach"
    """The task: fetch_reach, fetch_push, fetch_slide, fetch_pick_and_place, hand_reach,
    hand_block, hand_block_rotate_z, hand_block_rotate_parallel, hand_block_rotate_xyz, hand_egg,
    hand_egg_rotate, hand_pen, hand_pen_rotate (tasks.ALL)."""
    policy: Literal["scripted", "zero", "random"] = "scripted"
    """Who acts: the task's scripted controller, zero actions, or uniform random actions."""
    video: pathlib.Path = pathlib.Path("runs/render/episode.mp4")
    """Output MP4 path; a PNG of the middle frame is written beside it."""
    video_episodes: int = 2
    """Number of episodes, one after another in the video."""
    seed: int = 0
    """Seed of the task (object starts and goals) and of random actions."""
    camera: str | None = None
    """Camera name in the scene (Fetch: front, close, top, side; hand: front); None: the
    task's video camera."""
    width: int = 640
    """Frame width in pixels."""
    height: int = 480
    """Frame height in pixels."""
    frame_png: pathlib.Path | None = None
    """Where to write a PNG frame (default: the video path with .png)."""


def render_episodes(
    config: RenderConfig, policy=None, task_kwargs: dict | None = None
) -> tuple[list[np.ndarray], list[float]]:
    """Runs `config.video_episodes` episodes and returns their frames and final successes.

    Args:
        config: what to render.
        policy: optional `GoalObservation -> action`; overrides `config.policy`.
        task_kwargs: options of `tasks.load` (a trained policy's task settings).
    """
    if config.video_episodes < 1:
        raise ValueError(f"video_episodes must be at least 1, got {config.video_episodes}")
    if config.width < 16 or config.height < 16:
        raise ValueError(f"frame size {config.width}x{config.height} is too small")
    env = GoalEnv(tasks.load(config.task, seed=config.seed, **(task_kwargs or {})))
    camera = config.camera or env.task.video_camera
    model = env.physics.model
    cameras = [model.id2name(index, "camera") for index in range(model.ncam)]
    if camera not in cameras:
        raise ValueError(f"no camera {camera!r} in {config.task}; its cameras: {cameras}")
    rng = np.random.default_rng(config.seed)
    if policy is None:
        if config.policy == "scripted":
            from agents.scripted import scripted_policy

            policy = scripted_policy(config.task)
        elif config.policy == "zero":
            policy = lambda _: np.zeros(env.goal_spec.action_dim)  # noqa: E731
        else:
            policy = lambda _: rng.uniform(-1, 1, env.goal_spec.action_dim)  # noqa: E731

    def frame():
        return env.render(config.height, config.width, camera)

    frames, successes = [], []
    for _ in range(config.video_episodes):
        timestep = env.reset()
        frames.append(check_rendering(frame))
        while not timestep.last():
            timestep = env.step(policy(timestep.observation))
            frames.append(frame())
        successes.append(env.is_success)
    return frames, successes


def record(
    config: RenderConfig, policy=None, task_kwargs: dict | None = None
) -> tuple[pathlib.Path, list[float]]:
    """Renders the episodes (`render_episodes`) to `config.video` and their middle frame to a
    PNG (`config.frame_png`, or beside the video); returns the video's path and the episodes'
    final successes."""
    frames, successes = render_episodes(config, policy, task_kwargs)
    video = write_video(config.video, frames)
    png = config.frame_png or config.video.with_suffix(".png")
    write_png(png, frames[len(frames) // 2])
    print(f"wrote {video} ({len(frames)} frames) and {png}; final success {successes}")
    return video, successes


def main(config: RenderConfig) -> pathlib.Path:
    return record(config)[0]


if __name__ == "__main__":
    cli.run(main, RenderConfig)
