"""Run directories, metrics logs and checkpoints.

Checkpoints use the project's one format (`agents.checkpoint`: arrays in an `.npz` and a JSON
manifest, written atomically, read without running code). A run directory is inspected before
a run starts and touched only once the run is known to be able to start (`inspect_run_dir`,
then `open_run_dir`). `metrics.jsonl` is appended one whole line at a time; a torn last line
(a kill mid-write) is dropped with a warning, and rewrites go through a temporary file.
"""

import fcntl
import json
import os
import pathlib
import shutil
import warnings
from typing import Any, Literal

import jax
import numpy as np

from agents.checkpoint import CheckpointError, SavedTree, fault_here, kill_self, restore_like  # noqa: F401 (re-exported)
from agents.checkpoint import load as _load
from agents.checkpoint import save as _save

LATEST, BEST, CVAE = "latest.npz", "best.npz", "cvae.npz"
# What `latest.npz` must hold to resume a run.
RESUME_KEYS = (
    "config",
    "epoch",
    "env_steps",
    "elapsed",
    "state",
    "best_success",
    "replay_episodes",
    "replay_size",
    "replay_insert_index",
    "act_key",
    "train_env_random_state",
    "eval_env_random_state",
)


class RunDirectoryExistsError(FileExistsError):
    """The run directory exists and neither --overwrite nor --resume was given."""


class RunLockedError(RuntimeError):
    """Another process is writing the run directory."""


RunStart = Literal["new", "resume", "replace"]
LOCK = ".lock"
# What a run writes before its first epoch ends: a folder holding nothing else is a run that
# never got going (killed while it compiled), started again without --overwrite.
_STARTUP_FILES = ("config.json", "host.json", "metrics.jsonl", LOCK)


def _held(run_dir: pathlib.Path) -> list[pathlib.Path]:
    """The files of `run_dir` that a new run would lose: all but the lock, temporary files, the
    files a run writes before its first epoch, and empty folders."""
    held = []
    for path in sorted(run_dir.rglob("*")):
        if path.is_dir() or path.name.endswith(".tmp"):
            continue
        relative = path.relative_to(run_dir)
        startup = len(relative.parts) == 1 and path.name in _STARTUP_FILES
        if startup and (path.name != "metrics.jsonl" or path.stat().st_size == 0):
            continue
        held.append(relative)
    return held


def _listing(files: list[pathlib.Path], limit: int = 6) -> str:
    names = ", ".join(str(f) for f in files[:limit])
    return names + (f" and {len(files) - limit} more" if len(files) > limit else "")


def inspect_run_dir(run_dir: pathlib.Path, *, overwrite: bool, resume: bool) -> RunStart:
    """Decides how a run starts in `run_dir`, touching nothing.

    Returns:
        "resume" (continue its latest checkpoint), "replace" (delete what is there first:
        --overwrite, or a folder that holds only what a run writes before its first epoch) or
        "new".

    Raises:
        RunDirectoryExistsError: it holds a run or any other file and neither flag allows
            touching it (the message lists what --overwrite would remove).
        CheckpointError: --resume where there is nothing to resume.
    """
    run_dir = pathlib.Path(run_dir)
    if not run_dir.exists():
        if resume:
            raise CheckpointError(f"--resume: {run_dir} does not exist")
        return "new"
    if not run_dir.is_dir():
        raise RunDirectoryExistsError(f"run directory {run_dir} is a file")
    checkpoints = run_dir / "checkpoints"
    has_checkpoint = (checkpoints / LATEST).exists()
    old_checkpoint = (checkpoints / "latest.pkl").exists()
    metrics = run_dir / "metrics.jsonl"
    has_metrics = metrics.exists() and metrics.stat().st_size > 0
    held = _held(run_dir)
    if not (has_checkpoint or old_checkpoint or has_metrics):
        if not held:
            # Only a config.json, host.json, temporary files or the lock: a run that failed
            # before its first epoch ended. Nothing of value is lost by starting it again.
            present = [p for p in run_dir.iterdir() if p.name != LOCK]
            return "replace" if present else "new"
        if not overwrite:
            raise RunDirectoryExistsError(
                f"run directory {run_dir} holds no run to resume but holds {_listing(held)}; "
                "pass --overwrite to remove them and start a new run there"
            )
        return "replace"
    if overwrite:
        return "replace"
    if resume:
        if has_checkpoint:
            return "resume"
        if old_checkpoint:
            raise CheckpointError(
                f"--resume: {checkpoints / 'latest.pkl'} is a checkpoint of format 1 (a pickle); "
                "convert it first: python -m experiments.convert_checkpoint "
                f"{checkpoints / 'latest.pkl'}"
            )
        raise CheckpointError(f"--resume: no checkpoint in {checkpoints} (only metrics are kept)")
    raise RunDirectoryExistsError(
        f"run directory {run_dir} exists (it holds {_listing(held)}); pass --resume to continue "
        "it or --overwrite to replace it"
    )


def open_run_dir(run_dir: pathlib.Path, start: RunStart) -> None:
    """Prepares `run_dir` for a run that `inspect_run_dir` allowed and that can now start: a
    replaced run's files are removed (all but the lock the caller holds)."""
    run_dir = pathlib.Path(run_dir)
    if start == "replace" and run_dir.exists():
        for path in run_dir.iterdir():
            if path.name == LOCK:
                continue
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)


class RunLock:
    """The one writer of a run directory: an advisory `fcntl` lock on `<run_dir>/.lock`.

    Taken before anything else is written in the folder and held until `release` (or the
    process's death: the kernel drops the lock with the file descriptor, so a killed run never
    leaves a stale lock). The lock file names its holder (pid and host) for the message a
    second writer gets. A folder the lock created and that holds nothing else when the lock is
    released (a run refused before it started) is removed again; a waiter that then finds its
    lock file gone takes the lock anew.

    Raises:
        RunLockedError: another process holds the lock (after `wait` seconds, when given).
        RunDirectoryExistsError: `run_dir` is a file.
    """

    def __init__(self, run_dir: pathlib.Path, wait: float = 0.0, poll: float = 0.5):
        import socket
        import time

        self.run_dir = pathlib.Path(run_dir)
        self.path = self.run_dir / LOCK
        self.created = not self.run_dir.exists()
        self._descriptor = None
        deadline = time.monotonic() + wait
        while self._descriptor is None:
            if self.run_dir.exists() and not self.run_dir.is_dir():
                raise RunDirectoryExistsError(f"run directory {self.run_dir} is a file")
            self.run_dir.mkdir(parents=True, exist_ok=True)
            descriptor = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(descriptor)
                if time.monotonic() >= deadline:
                    try:
                        holder = self.path.read_text(errors="replace").strip()
                    except FileNotFoundError:
                        holder = ""
                    raise RunLockedError(
                        f"run directory {self.run_dir} is being written by "
                        f"{holder or 'another process'}; a run folder has one writer (wait for "
                        "it to end, or stop it)"
                    ) from None
                time.sleep(poll)
                continue
            try:
                same = os.stat(self.path).st_ino == os.fstat(descriptor).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._descriptor = descriptor
            else:  # the holder removed the folder as we waited: lock the new one
                os.close(descriptor)
        os.ftruncate(self._descriptor, 0)
        os.write(self._descriptor, f"pid {os.getpid()} on host {socket.gethostname()}\n".encode())

    def release(self) -> None:
        """Drops the lock; removes the folder when the lock made it and it holds nothing else."""
        if self._descriptor is None:
            return
        left = {p.name for p in self.run_dir.iterdir()}
        checkpoints = self.run_dir / "checkpoints"
        if self.created and left <= {LOCK, "checkpoints"}:
            if not checkpoints.exists() or not any(checkpoints.iterdir()):
                if checkpoints.exists():
                    checkpoints.rmdir()
                self.path.unlink()  # still holding the lock: a waiter sees its file gone
                self.run_dir.rmdir()
        fcntl.flock(self._descriptor, fcntl.LOCK_UN)
        os.close(self._descriptor)
        self._descriptor = None

    def __enter__(self) -> "RunLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def write_text_atomic(path: pathlib.Path, text: str) -> pathlib.Path:
    """Writes `text` to a temporary file, fsyncs it and renames it over `path`."""
    path = pathlib.Path(path)
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "w") as file:
        file.write(text)
        file.flush()
        os.fsync(file.fileno())
    os.replace(temporary, path)
    return path


HOST = "host.json"
# The packages whose versions decide a run's floating-point results.
HOST_PACKAGES = ("jax", "jaxlib", "mujoco", "numpy", "dm-haiku", "optax", "distrax")


def host() -> dict:
    """The machine and software a run trains on: training is deterministic for a config and
    seed on one host, and a retrained run may differ on another CPU or package version."""
    import importlib.metadata
    import platform

    cpu, ids, simd = platform.processor() or platform.machine(), {}, []
    try:
        with open("/proc/cpuinfo") as file:
            fields = dict(
                (k.strip(), v.strip())
                for k, v in (line.split(":", 1) for line in file if ":" in line)
            )
        cpu = fields.get("model name", cpu)
        ids = {k: fields[k] for k in ("cpu family", "model", "stepping") if k in fields}
        simd = sorted(f for f in fields.get("flags", "").split() if f.startswith(("avx", "fma")))
    except OSError:  # not Linux
        pass
    versions = {}
    for name in HOST_PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "cpu": cpu,
        **{k.replace(" ", "_"): v for k, v in ids.items()},
        "simd": simd,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "packages": versions,
    }


def record_host(run_dir: pathlib.Path, epoch: int) -> list[dict]:
    """Adds this host to `run_dir/host.json` (a list: the host of each stretch of the run, from
    the epoch it started at) when it differs from the last one listed; returns the list."""
    path = pathlib.Path(run_dir) / HOST
    # A new run, or one with no (or a damaged) host.json: this host starts the list.
    hosts = (read_hosts(run_dir) or []) if epoch else []
    here = host()
    if not hosts or {k: v for k, v in hosts[-1].items() if k != "from_epoch"} != here:
        hosts.append({"from_epoch": epoch, **here})
        write_text_atomic(path, json.dumps(hosts, indent=2))
    return hosts


def read_hosts(run_dir: pathlib.Path) -> list[dict] | None:
    """The hosts listed in `run_dir/host.json`; None when it is missing or damaged."""
    try:
        hosts = json.loads((pathlib.Path(run_dir) / HOST).read_text())
    except (FileNotFoundError, ValueError):
        return None
    return hosts if isinstance(hosts, list) else None


def hosts_differ(a: list[dict], b: list[dict]) -> str | None:
    """How the hosts of two host.json lists differ ("cpu X kept, Y now"), None when alike."""

    def strip(hosts):
        return [{k: v for k, v in h.items() if k != "from_epoch"} for h in hosts]

    for x, y in zip(strip(a), strip(b), strict=False):
        if x != y:
            key = next(k for k in sorted(x.keys() | y.keys()) if x.get(k) != y.get(k))
            return f"{key} {x.get(key)} kept, {y.get(key)} now"
    if len(a) != len(b):
        return f"{len(a)} hosts kept, {len(b)} now"
    return None


def to_numpy(tree):
    """Device arrays to NumPy; plain values (strings, numbers) stay as they are."""
    return jax.tree.map(lambda x: np.asarray(x) if isinstance(x, jax.Array) else x, tree)


def save_checkpoint(path: pathlib.Path, payload: dict[str, Any]) -> pathlib.Path:
    """Writes a run checkpoint (pytrees of arrays and plain values) atomically."""
    return _save(path, payload, kind="run")


def load_checkpoint(path: pathlib.Path, required=("config", "state")) -> dict[str, Any]:
    """Reads a run checkpoint; pytrees come back as `SavedTree`s (see `restore_like`).

    Raises:
        CheckpointError: missing, a format-1 pickle, corrupt, a CVAE checkpoint, or lacking
            one of `required`.
    """
    return _load(path, kind="run", required=required)


def resolve_checkpoint(path: pathlib.Path, name: str = BEST) -> pathlib.Path:
    """A checkpoint file from a file path or a run directory (its `checkpoints/<name>`)."""
    path = pathlib.Path(path)
    if path.is_dir():
        for candidate in (path / "checkpoints" / name, path / name):
            if candidate.exists():
                return candidate
        old = path / "checkpoints" / pathlib.Path(name).with_suffix(".pkl").name
        if old.exists():
            return old  # load_checkpoint refuses it with the conversion command
        raise CheckpointError(f"no checkpoint {name} under {path}")
    return path


class MetricsLog:
    """Appends one JSON object per line to metrics.jsonl, each line in one write."""

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)

    def truncate(self, records: list[dict]) -> None:
        """Replaces the file by `records` (a resumed run's, up to its checkpoint) atomically."""
        write_text_atomic(self.path, "".join(_line(record) for record in records))

    def write(self, record: dict) -> None:
        data = _line(record).encode()
        descriptor = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            if fault_here("metrics"):
                os.write(descriptor, data[: len(data) // 2])
                os.fsync(descriptor)
                kill_self()
            written = os.write(descriptor, data)
            if written != len(data):  # a full disk: say so rather than leave half a line
                raise OSError(f"{self.path}: wrote {written} of {len(data)} bytes")
            os.fsync(descriptor)
        finally:
            os.close(descriptor)


def _line(record: dict) -> str:
    return json.dumps({key: plain(value) for key, value in record.items()}) + "\n"


def plain(value):
    """A NumPy or JAX scalar as the Python number JSON takes; anything else as it is."""
    if isinstance(value, (np.generic, np.ndarray)) or hasattr(value, "dtype"):
        return np.asarray(value).item()
    return value


def read_metrics(path: pathlib.Path) -> list[dict]:
    """The records of a metrics.jsonl (or of a run directory's).

    A torn last line (a write cut short) is dropped with a warning.

    Raises:
        FileNotFoundError: no such file.
        ValueError: a damaged line before the last, naming the file and the line.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "metrics.jsonl"
    if not path.exists():
        raise FileNotFoundError(f"no metrics file {path}")
    lines = path.read_text(errors="replace").split("\n")
    records = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            if not isinstance(record, dict):
                raise ValueError("not a JSON object")
        except ValueError as error:
            if number == len(lines):  # no newline after it: the write was cut short
                warnings.warn(
                    f"{path}: dropped a torn last line ({len(line)} characters)", stacklevel=2
                )
                break
            raise ValueError(f"{path}, line {number}: not a metrics record ({error})") from None
        records.append(record)
    return records


def reached_stop(record: dict, stop_at_success: float | None) -> bool:
    """Whether an epoch's record meets the run's `stop_at_success` (the run stops there)."""
    return stop_at_success is not None and record.get("eval/success_rate", -1.0) >= stop_at_success


def budget_spent(record: dict, config) -> bool:
    """Whether a run (a TrainConfig) stops after the epoch of `record`: its stop_at_success,
    max_env_steps or max_minutes is reached."""
    steps = config.max_env_steps is not None and record["env_steps"] >= config.max_env_steps
    minutes = config.max_minutes is not None and record["wall_clock"] >= 60 * config.max_minutes
    return steps or minutes or reached_stop(record, config.stop_at_success)


def run_finished(config) -> bool:
    """Whether a run (a TrainConfig) has logged its last epoch or stopped at its budget
    (`budget_spent`)."""
    try:
        records = read_metrics(config.run_dir)
    except FileNotFoundError:
        return False
    if not records:
        return False
    last = records[-1]
    return budget_spent(last, config) or last["epoch"] + 1 >= config.epochs
