"""Converts checkpoints of format 1 (pickles) to the current format:

    python -m experiments.convert_checkpoint runs/fetch_push/default/seed_0

A plain unpickling runs whatever code the file carries, which is why the project no longer
loads pickles. This command is the one place that reads them, and it reads them through an
allow-list (`SafeUnpickler`): NumPy arrays and scalars, plain containers, numbers, strings and
the named tuples of this project's and optax's training states, which hold data and run no code.
Any other object (a function to call, a class of another module) is refused before it is
built, with the file named. A run directory given converts its `checkpoints/latest.pkl`,
`best.pkl` and `cvae.pkl`, nothing else. Each `NAME.pkl` gets a `NAME.npz` beside it (run
checkpoints and CVAE checkpoints alike); the pickle is left in place for you to delete.
"""

import dataclasses
import importlib
import io
import pathlib
import pickle

import jax
import numpy as np
import tyro

from agents import checkpoint
from experiments import cli

RUN_FORMAT_1, CVAE_FORMAT_1 = "cvae-her-checkpoint/1", "cvae-her-cvae/1"
# The checkpoints format 1 wrote in a run directory.
NAMES = ("latest.pkl", "best.pkl", "cvae.pkl")

# What a format-1 checkpoint may hold beyond plain containers, numbers and strings: the
# callables pickle uses to rebuild NumPy arrays, dtypes and scalars (from either of NumPy's
# module names).
_NUMPY = {
    (module, name)
    for module in ("numpy.core.multiarray", "numpy._core.multiarray")
    for name in ("_reconstruct", "scalar")
} | {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("collections", "OrderedDict"),
}
# Packages whose named tuples (a training state, an optimiser state, episodes) may be rebuilt.
_NAMED_TUPLE_PACKAGES = ("agents", "optax", "haiku")


class SafeUnpickler(pickle.Unpickler):
    """Unpickles NumPy data, plain containers and named tuples of the training state only.

    Raises:
        pickle.UnpicklingError: the file asks for anything else (naming it), before it is built.
    """

    def find_class(self, module: str, name: str):
        if (module, name) in _NUMPY:
            return super().find_class(module, name)
        package = module.split(".")[0]
        if package in _NAMED_TUPLE_PACKAGES and "." not in name and name.isidentifier():
            found = getattr(importlib.import_module(module), name, None)
            if isinstance(found, type) and issubclass(found, tuple) and hasattr(found, "_fields"):
                return found  # a named tuple: building it stores its fields, nothing else
        raise pickle.UnpicklingError(f"it asks for {module}.{name}, which is not data")


def safe_load(data: bytes):
    """The object of a pickle that `SafeUnpickler` allows."""
    return SafeUnpickler(io.BytesIO(data)).load()


@dataclasses.dataclass(frozen=True, kw_only=True)
class ConvertConfig:
    """Which pickles to convert."""

    paths: tyro.conf.Positional[tuple[pathlib.Path, ...]]
    """`.pkl` files, or run directories (their checkpoints/latest.pkl, best.pkl, cvae.pkl)."""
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
    try:
        payload = safe_load(path.read_bytes())  # the project's one unpickling, allow-listed
    except pickle.UnpicklingError as error:
        raise ValueError(f"{path} is refused: {error}; it was not unpickled") from None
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
            found = [
                folder / name
                for folder in (path / "checkpoints", path)
                for name in NAMES
                if (folder / name).is_file()
            ]
            if not found:
                names = ", ".join(NAMES)
                raise FileNotFoundError(f"no {names} under {path} or {path / 'checkpoints'}")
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
