"""Off-screen rendering: an MP4 and a PNG come out, and the goal marker is in the frame."""

import imageio.v2 as imageio

from experiments import render


def test_render_writes_video_and_frame(tmp_path):
    out = tmp_path / "reach.mp4"
    config = render.RenderConfig(
        task="fetch_reach", policy="scripted", video=out, video_episodes=1, width=160, height=120
    )
    render.main(config)
    frames = [frame for frame in imageio.get_reader(out)]  # len() is inf for MP4
    assert len(frames) == 51
    assert frames[0].shape == (120, 160, 3)
    png = imageio.imread(out.with_suffix(".png"))
    assert png.shape == (120, 160, 3) and png.std() > 5  # not a blank image


def test_goal_marker_is_visible():
    config = render.RenderConfig(
        task="fetch_push", policy="zero", video_episodes=1, camera="top", width=240, height=240
    )
    frames, _ = render.render_episodes(config)
    frame = frames[0].astype(int)
    red = (frame[..., 0] > 150) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    assert red.sum() > 10


def test_bad_render_settings():
    import pytest

    with pytest.raises(ValueError):
        render.render_episodes(render.RenderConfig(task="fetch_reach", video_episodes=0))
    with pytest.raises(ValueError, match="fetch_reach"):
        render.render_episodes(render.RenderConfig(task="fetch_rech", video_episodes=1))
    with pytest.raises(ValueError, match="too small"):
        render.render_episodes(render.RenderConfig(task="fetch_reach", width=8, height=8))
