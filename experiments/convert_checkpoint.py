"""Converts checkpoints of format 1 (pickles) to the current format: `python -m
experiments.convert_checkpoint runs/fetch_push/default/seed_0`.

Unpickling runs whatever code the file carries, which is why the project no longer loads
pickles. Convert only files you trust (ones your own runs wrote): this command is the one place
that unpickles, and only the paths you name. Each `NAME.pkl` gets a `NAME.npz` beside it (run
checkpoints and CVAE checkpoints alike); the pickle is left in place for you to delete.
"""

import dataclasses
import pathlib
import pickle

import jax
import numpy as np

from agents import checkpoint
from experiments import cli

RUN_FORMAT_1, CVAE_FORMAT_1 = "cvae-her-checkpoint/1", "cvae-her-cvae/1"


@dataclasses.dataclass(frozen=True, kw_only=True)
class ConvertConfig:
    """Which pickles to convert."""

    paths: tuple[pathlib.Path, ...]
    """`.pkl` files, or run directories (every `checkpoints/*.pkl` in them)."""
    overwrite: bool = False
    """Replace an `.npz` that already exists beside a pickle."""


def _plain(value):
    if isinstance(value, (np.generic, np.ndarray)) and np.ndim(value) == 0:
        return np.asarray(value).item()
    return value


def convert_payload(payload) -> tuple[dict, str]:
    """The current form of an unpickled format-1 payload, and its kind.

    Raises:
        ValueError: not a format-1 checkpoint of this project.
    """
    if not isinstance(payload, dict) or payload.get("format") not in (RUN_FORMAT_1, CVAE_FORMAT_1):
        raise ValueError("not a format-1 checkpoint of this project")
    payload = dict(payload)
    if payload.pop("format") == CVAE_FORMAT_1:
        normalizer = payload.get("normalizer")
        payload["state"] = checkpoint.as_tree(payload["state"])
        payload["normalizer"] = None if normalizer is None else checkpoint.as_tree(normalizer)
        return payload, "cvae"
    if isinstance(payload.get("config"), dict):
        payload["config"] = jax.tree.map(_plain, payload["config"])
    replay = payload.pop("replay", None)
    if replay is not None:
        payload["replay_episodes"] = replay["episodes"]
        payload["replay_size"] = int(replay["size"])
        payload["replay_insert_index"] = int(replay["insert_index"])
    for key in ("epoch", "env_steps"):
        if key in payload:
            payload[key] = int(payload[key])
    for key in ("elapsed", "best_success", "eval_success"):
        if key in payload:
            payload[key] = float(payload[key])
    for key in ("train_env_random_state", "eval_env_random_state"):
        if key in payload:
            name, keys, position, has_gauss, cached = payload[key]
            payload[key] = (str(name), np.asarray(keys), int(position), int(has_gauss), cached)
    return payload, "run"


def convert(path: pathlib.Path, overwrite: bool = False) -> pathlib.Path:
    """Writes `path.with_suffix(".npz")` from the pickle `path`.

    Raises:
        ValueError: not a format-1 checkpoint. FileExistsError: the `.npz` exists.
    """
    path = pathlib.Path(path)
    out = path.with_suffix(".npz")
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it")
    with open(path, "rb") as file:
        try:
            payload = pickle.load(file)  # the one unpickling of the project, of a trusted file
        except Exception as error:
            raise ValueError(f"{path} is not a readable pickle: {error!r}") from None
    try:
        converted, kind = convert_payload(payload)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return checkpoint.save(out, converted, kind=kind)


def main(config: ConvertConfig) -> list[pathlib.Path]:
    files = []
    for path in config.paths:
        if path.is_dir():
            found = sorted((path / "checkpoints").glob("*.pkl")) + sorted(path.glob("*.pkl"))
            if not found:
                raise FileNotFoundError(f"no .pkl checkpoints under {path}")
            files += found
        elif path.exists():
            files.append(path)
        else:
            raise FileNotFoundError(f"{path} does not exist")
    written = []
    for path in files:
        written.append(convert(path, config.overwrite))
        print(f"{path} -> {written[-1]}")
    return written


if __name__ == "__main__":
    cli.run(main, ConvertConfig)
