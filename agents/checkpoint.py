"""The one checkpoint format of the project: arrays in an `.npz`, everything else as JSON.

A checkpoint is a NumPy `.npz` (a zip) holding numbered arrays and a JSON manifest (stored as
a uint8 array) that names the format, its version, what the file holds (`kind`: "run" or
"cvae") and the payload: plain values inline, arrays by reference, and pytrees (a training
state, replay episodes, normaliser statistics) as their key paths with references to their
leaves. Reading it runs no code: `np.load(allow_pickle=False)` refuses object arrays and the
manifest is parsed by `json`. Writing goes to a temporary file that is fsynced and renamed
over the old one, so a crash mid-write leaves the previous checkpoint loadable.

Checkpoints of format 1 were pickles; they are refused with the command that converts a file
you trust (`python -m experiments.convert_checkpoint`).
"""

import json
import os
import pathlib
import signal
import zipfile
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import jax
import numpy as np

FORMAT = "cvae-her-checkpoint"
VERSION = 2
KINDS = ("run", "cvae")
_MANIFEST = "__manifest__"
_ARRAY, _TREE, _TUPLE = "__array__", "__tree__", "__tuple__"
_PICKLE_MAGIC = b"\x80"
_ZIP_MAGIC = b"PK\x03\x04"


# Fault injection for the kill tests (tests/reliability): CVAE_HER_FAULT="checkpoint:N" or
# "metrics:N" makes the N-th such write of the process stop halfway and SIGKILL the process.
FAULT_VARIABLE = "CVAE_HER_FAULT"
_fault_counts: dict[str, int] = {}


def fault_here(point: str) -> bool:
    """Whether `FAULT_VARIABLE` asks this write (the N-th at `point`) to be cut by a kill."""
    spec = os.environ.get(FAULT_VARIABLE)
    if not spec:
        return False
    name, _, count = spec.partition(":")
    if name != point:
        return False
    _fault_counts[point] = _fault_counts.get(point, 0) + 1
    return _fault_counts[point] == int(count or 1)


def kill_self() -> None:
    """SIGKILLs this process (no handler, no cleanup), as a crash or the OOM killer would."""
    os.kill(os.getpid(), signal.SIGKILL)


class CheckpointError(RuntimeError):
    """A checkpoint could not be read, is not one of this project, or does not fit this run."""


class SavedTree(NamedTuple):
    """A pytree as saved: the key paths of its leaves (`jax.tree_util.keystr`) and the leaves
    (NumPy arrays or plain scalars). `restore_like` puts it back into a template's structure."""

    paths: tuple[str, ...]
    leaves: tuple[Any, ...]

    def as_dict(self) -> dict[str, Any]:
        """`{key path: leaf}`, for reading a saved tree without its template."""
        return dict(zip(self.paths, self.leaves))

    def subtree(self, prefix: str) -> "SavedTree":
        """The leaves under `prefix` (a key path such as ".actor_params"), prefix removed."""
        kept = [
            (path[len(prefix) :], leaf)
            for path, leaf in zip(self.paths, self.leaves)
            if path == prefix or (path.startswith(prefix) and path[len(prefix)] in "[.")
        ]
        return SavedTree(tuple(p for p, _ in kept), tuple(leaf for _, leaf in kept))


def as_tree(value) -> SavedTree:
    """Any pytree (tuples and dicts of NamedTuples included) as one `SavedTree`, so that
    `restore_like` restores it whole into a template of the same structure."""
    with_paths, _ = jax.tree_util.tree_flatten_with_path(value)
    return SavedTree(
        tuple(jax.tree_util.keystr(path) for path, _ in with_paths),
        tuple(np.asarray(leaf) if _is_array(leaf) else leaf for _, leaf in with_paths),
    )


def _is_array(value) -> bool:
    return isinstance(value, (np.ndarray, np.generic, jax.Array))


def _encode(value, arrays: list[np.ndarray], where: str):
    """A JSON-ready form of `value`, with its arrays appended to `arrays`."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if _is_array(value):
        array = np.asarray(value)
        if array.dtype.hasobject:
            raise TypeError(f"{where}: object arrays cannot be saved")
        arrays.append(array)
        return {_ARRAY: len(arrays) - 1}
    if type(value) is dict:
        for key in value:
            if not isinstance(key, str) or key in (_ARRAY, _TREE, _TUPLE):
                raise TypeError(f"{where}: dict key {key!r} cannot be saved")
        return {key: _encode(item, arrays, f"{where}['{key}']") for key, item in value.items()}
    if type(value) is list:
        return [_encode(item, arrays, f"{where}[{i}]") for i, item in enumerate(value)]
    if type(value) is tuple:
        return {_TUPLE: [_encode(item, arrays, f"{where}[{i}]") for i, item in enumerate(value)]}
    if isinstance(value, SavedTree):
        paths, leaves = list(value.paths), list(value.leaves)
    else:  # any other pytree: a NamedTuple state, optax states, haiku parameters
        with_paths, _ = jax.tree_util.tree_flatten_with_path(value)
        if len(with_paths) == 1 and with_paths[0][0] == ():
            raise TypeError(f"{where}: values of type {type(value).__name__} cannot be saved")
        paths = [jax.tree_util.keystr(path) for path, _ in with_paths]
        leaves = [leaf for _, leaf in with_paths]
    encoded = []
    for path, leaf in zip(paths, leaves):
        if not (_is_array(leaf) or isinstance(leaf, (bool, int, float, str))):
            raise TypeError(f"{where}{path}: leaves of type {type(leaf).__name__} cannot be saved")
        encoded.append(_encode(leaf, arrays, f"{where}{path}"))
    return {_TREE: paths, "leaves": encoded}


def _decode(value, arrays: Mapping[str, np.ndarray], where: str):
    """The inverse of `_encode`; raises CheckpointError on anything it did not write."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, list):
        return [_decode(item, arrays, where) for item in value]
    if not isinstance(value, dict):
        raise CheckpointError(f"{where}: unexpected manifest entry {type(value).__name__}")
    if _ARRAY in value:
        name = f"a{value[_ARRAY]}"
        if name not in arrays:
            raise CheckpointError(f"{where}: the manifest names array {name}, the file lacks it")
        return arrays[name]
    if _TUPLE in value:
        return tuple(_decode(item, arrays, where) for item in value[_TUPLE])
    if _TREE in value:
        paths, leaves = value[_TREE], value.get("leaves")
        if not (
            isinstance(paths, list)
            and isinstance(leaves, list)
            and len(paths) == len(leaves)
            and all(isinstance(path, str) for path in paths)
        ):
            raise CheckpointError(f"{where}: malformed saved tree")
        return SavedTree(tuple(paths), tuple(_decode(leaf, arrays, where) for leaf in leaves))
    return {key: _decode(item, arrays, where) for key, item in value.items()}


def save(
    path: pathlib.Path, payload: Mapping[str, Any], kind: str, compress: bool = False
) -> pathlib.Path:
    """Writes `payload` (plain values, arrays and pytrees of arrays) atomically.

    Args:
        path: the file to write (conventionally `*.npz`); its folder is created.
        payload: str keys; values of plain JSON types, arrays, tuples, or pytrees of arrays.
        kind: what the file holds, one of `KINDS`.
        compress: deflate the arrays (kept hand-offs in git; `load` reads either).

    Returns:
        `path`.

    Raises:
        TypeError: a value that this format does not hold (an object, an object array).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: list[np.ndarray] = []
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "payload": _encode(dict(payload), arrays, "payload"),
    }
    text = json.dumps(manifest, allow_nan=True).encode()
    members = {f"a{index}": array for index, array in enumerate(arrays)}
    members[_MANIFEST] = np.frombuffer(text, dtype=np.uint8)
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as file:
        (np.savez_compressed if compress else np.savez)(file, **members)
        file.flush()
        if fault_here("checkpoint"):
            file.truncate(file.tell() // 2)
            os.fsync(file.fileno())
            kill_self()
        os.fsync(file.fileno())
    os.replace(temporary, path)
    _fsync_directory(path.parent)
    return path


def _fsync_directory(folder: pathlib.Path) -> None:
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:  # some file systems do not open folders
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def load(
    path: pathlib.Path, kind: str | None = None, required: Iterable[str] = ()
) -> dict[str, Any]:
    """Reads a checkpoint written by `save`, running no code from the file.

    Args:
        path: the checkpoint file.
        kind: the kind expected ("run" or "cvae"), or None for either.
        required: payload keys that must be present.

    Returns:
        The payload, with `"kind"` added; pytrees come back as `SavedTree`s.

    Raises:
        CheckpointError: missing, a pickle of format 1, corrupt, of another kind or version,
            or lacking a required key; the message names the file.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    with open(path, "rb") as file:
        head = file.read(4)
    if head[:1] == _PICKLE_MAGIC:
        raise CheckpointError(
            f"{path} is a pickle (checkpoint format 1), which is not loaded because unpickling "
            "a file runs the code it carries; if you trust the file, convert it with "
            f"`python -m experiments.convert_checkpoint {path}`"
        )
    if head != _ZIP_MAGIC:
        raise CheckpointError(f"{path} is not a {FORMAT} file (corrupt, or another format)")
    try:
        with np.load(path, allow_pickle=False) as data:
            if _MANIFEST not in data.files:
                raise CheckpointError(f"{path} is not a {FORMAT} file (no manifest)")
            manifest = json.loads(data[_MANIFEST].tobytes().decode())
            arrays = {name: data[name] for name in data.files if name != _MANIFEST}
    except CheckpointError:
        raise
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError, UnicodeError) as error:
        raise CheckpointError(f"checkpoint {path} is corrupt: {error}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a {FORMAT} file")
    if manifest.get("version") != VERSION:
        raise CheckpointError(
            f"{path} has checkpoint version {manifest.get('version')!r}; this code reads "
            f"version {VERSION}"
        )
    if kind is not None and manifest.get("kind") != kind:
        raise CheckpointError(f"{path} holds a {manifest.get('kind')!r} checkpoint, not {kind!r}")
    payload = _decode(manifest.get("payload"), arrays, str(path))
    if not isinstance(payload, dict):
        raise CheckpointError(f"{path}: malformed manifest")
    missing = [key for key in required if key not in payload]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks {', '.join(missing)} (incomplete file)")
    return {**payload, "kind": manifest["kind"]}


def restore_like(template, saved, what: str, as_numpy: bool = False):
    """Puts a saved pytree back into the structure of `template`.

    Args:
        template: a pytree of this run (shapes and dtypes are taken from its leaves).
        saved: a `SavedTree` from `load`.
        what: names the tree in error messages.
        as_numpy: NumPy leaves instead of device arrays.

    Raises:
        CheckpointError: other key paths, other shapes, or not a saved tree.
    """
    with_paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    if isinstance(saved, np.ndarray) and len(with_paths) == 1 and with_paths[0][0] == ():
        saved = SavedTree(("",), (saved,))  # a single array saved as itself
    if not isinstance(saved, SavedTree):
        raise CheckpointError(f"checkpoint {what} is not a saved tree")
    paths = [jax.tree_util.keystr(path) for path, _ in with_paths]
    if list(saved.paths) != paths:
        extra = sorted(set(saved.paths) - set(paths))[:3]
        lacking = sorted(set(paths) - set(saved.paths))[:3]
        raise CheckpointError(
            f"checkpoint {what} has another structure ({len(saved.paths)} leaves, this run "
            f"{len(paths)}; only in the file: {extra or 'none'}; only in this run: "
            f"{lacking or 'none'})"
        )
    restored = []
    for path, (_, expected), value in zip(paths, with_paths, saved.leaves):
        if isinstance(expected, str):
            if value != expected and not isinstance(value, str):
                raise CheckpointError(f"checkpoint {what}{path} is not a string")
            restored.append(value)
            continue
        value = np.asarray(value)
        if value.shape != np.shape(expected) or value.dtype.kind not in "biufc":
            raise CheckpointError(
                f"checkpoint {what}{path} has shape {value.shape}, this run expects "
                f"{np.shape(expected)} (another task or network size?)"
            )
        dtype = np.asarray(expected).dtype
        if isinstance(expected, (bool, int, float)):
            restored.append(type(expected)(value))
        elif as_numpy:
            restored.append(value.astype(dtype))
        else:
            restored.append(jax.numpy.asarray(value, dtype=dtype))
    return jax.tree.unflatten(treedef, restored)
