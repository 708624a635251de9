"""Run directories, metrics logs and checkpoints.

A checkpoint is one pickle of NumPy arrays and plain values with a format tag, written to a
temporary file and renamed, so an interruption never leaves a half-written checkpoint.
Loading checks the tag and compares every array's shape with the run's own template, so a
corrupt or mismatched file gives a clear `CheckpointError`.
"""

import json
import os
import pathlib
import pickle
import shutil
from typing import Any

import jax
import numpy as np

FORMAT = "cvae-her-checkpoint/1"


class CheckpointError(RuntimeError):
    """A checkpoint could not be read or does not fit this run."""


class RunDirectoryExistsError(FileExistsError):
    """The run directory exists and neither --overwrite nor --resume was given."""


def prepare_run_dir(run_dir: pathlib.Path, *, overwrite: bool, resume: bool) -> bool:
    """Creates the run directory; returns True when an existing run is to be resumed.

    Raises:
        RunDirectoryExistsError: it exists and neither flag allows touching it.
        CheckpointError: --resume on a directory without a checkpoint.
    """
    run_dir = pathlib.Path(run_dir)
    if run_dir.exists() and any(run_dir.iterdir()):
        if overwrite:
            shutil.rmtree(run_dir)
        elif resume:
            if not (run_dir / "checkpoints" / "latest.pkl").exists():
                raise CheckpointError(f"--resume: no checkpoint in {run_dir / 'checkpoints'}")
            return True
        else:
            raise RunDirectoryExistsError(
                f"run directory {run_dir} exists; pass --resume to continue it or --overwrite "
                "to replace it"
            )
    elif resume:
        raise CheckpointError(f"--resume: {run_dir} does not exist")
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    return False


def to_numpy(tree):
    """Device arrays to NumPy; plain values (strings, numbers) stay as they are."""
    return jax.tree.map(lambda x: np.asarray(x) if isinstance(x, jax.Array) else x, tree)


def save_checkpoint(path: pathlib.Path, payload: dict[str, Any]) -> pathlib.Path:
    """Writes `payload` (pytrees of arrays and plain values) atomically."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp")
    with open(temporary, "wb") as file:
        pickle.dump({"format": FORMAT, **to_numpy(payload)}, file, protocol=5)
    os.replace(temporary, path)
    return path


def load_checkpoint(path: pathlib.Path) -> dict[str, Any]:
    """Reads a checkpoint.

    Raises:
        CheckpointError: missing, unreadable (corrupt) or not a checkpoint of this project.
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        with open(path, "rb") as file:
            payload = pickle.load(file)
    except Exception as error:  # pickle raises many types on corrupt input
        raise CheckpointError(f"checkpoint {path} is corrupt: {error!r}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a {FORMAT} file")
    if isinstance(payload.get("config"), dict):
        # Checkpoints of the first version stored every setting as a 0-d NumPy array.
        payload["config"] = jax.tree.map(_plain, payload["config"])
    return payload


def restore_like(template, saved, what: str):
    """Returns `saved` as arrays shaped like `template`, or raises CheckpointError."""
    template_leaves, treedef = jax.tree.flatten(template)
    try:
        saved_leaves = treedef.flatten_up_to(saved)
    except (ValueError, TypeError) as error:
        raise CheckpointError(f"checkpoint {what} has another structure: {error}") from None
    restored = []
    for index, (expected, value) in enumerate(zip(template_leaves, saved_leaves)):
        value = np.asarray(value)
        if value.shape != np.shape(expected):
            raise CheckpointError(
                f"checkpoint {what} leaf {index} has shape {value.shape}, this run expects "
                f"{np.shape(expected)} (another task or network size?)"
            )
        restored.append(jax.numpy.asarray(value, dtype=np.asarray(expected).dtype))
    return jax.tree.unflatten(treedef, restored)


def resolve_checkpoint(path: pathlib.Path, name: str = "best.pkl") -> pathlib.Path:
    """A checkpoint file from a file path or a run directory (its `checkpoints/<name>`)."""
    path = pathlib.Path(path)
    if path.is_dir():
        for candidate in (path / "checkpoints" / name, path / name):
            if candidate.exists():
                return candidate
        raise CheckpointError(f"no checkpoint {name} under {path}")
    return path


class MetricsLog:
    """Appends one JSON object per line to metrics.jsonl."""

    def __init__(self, path: pathlib.Path, keep_until_epoch: int | None = None):
        self.path = pathlib.Path(path)
        if keep_until_epoch is not None and self.path.exists():
            # Resuming: drop records written after the checkpoint we continue from.
            kept = [r for r in read_metrics(self.path) if r.get("epoch", -1) <= keep_until_epoch]
            self.path.write_text("".join(json.dumps(r) + "\n" for r in kept))

    def write(self, record: dict) -> None:
        with open(self.path, "a") as file:
            file.write(json.dumps({k: _plain(v) for k, v in record.items()}) + "\n")


def _plain(value):
    if isinstance(value, (np.generic, np.ndarray)) or hasattr(value, "dtype"):
        return np.asarray(value).item()
    return value


def read_metrics(path: pathlib.Path) -> list[dict]:
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def reached_stop(record: dict, stop_at_success: float | None) -> bool:
    """Whether an epoch's record meets the run's `stop_at_success` (the run stops there)."""
    return stop_at_success is not None and record.get("eval/success_rate", -1.0) >= stop_at_success
