"""`make demo`: the main job on a built-in default.

Renders the scripted pick-and-place to `runs/demo/pick_and_place.mp4` with a PNG frame.
"""

import pathlib

from experiments import render


def main() -> None:
    out = pathlib.Path("runs/demo/pick_and_place.mp4")
    config = render.RenderConfig(
        task="fetch_pick_and_place", policy="scripted", out=out, episodes=3, camera="close"
    )
    render.main(config)


if __name__ == "__main__":
    main()
