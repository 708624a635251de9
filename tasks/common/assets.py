"""Resolves files under the repository's `assets/` folder (the one place that knows its path)."""

import pathlib

ASSETS_DIR = pathlib.Path(__file__).resolve().parents[2] / "assets"


def asset_path(*parts: str) -> pathlib.Path:
    """Returns the path of an asset file.

    Args:
        *parts: path components below `assets/`, e.g. `("fetch", "robot.xml")`.

    Raises:
        FileNotFoundError: the file is missing (a broken install or checkout).
    """
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"asset {'/'.join(parts)!r} not found at {path}")
    return path
