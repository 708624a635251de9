"""A study's grid of runs, run one after another or as Ray tasks over a cluster's cores.

A study describes its grid as `Job`s: a key (the run directory), what to do (train a run, or
evaluate one) and the keys of the jobs whose results it needs (the chains of the multi-goal
study: setting k starts from the best of settings 1..k-1, the accumulating CVAE from setting
k-1). `run_jobs` runs them:

- sequentially (the default, no Ray needed), in the order given;
- with `--ray` on a local Ray instance, or with `--ray-address HOST:PORT` on an existing
  cluster: every job is a Ray task of `--cpus-per-run` CPUs, started once its dependencies
  are done (a short job first, then the ready job with the longest chain after it), and
  results land in the same run directories as without Ray, where the reports read them.

Fault tolerance comes from the runs themselves: a job whose worker dies is retried by Ray
(`max_retries`), and a retried or restarted training job resumes from its latest checkpoint
(written atomically), whose `metrics.jsonl` is cut back to that checkpoint's epoch, so no epoch
is lost or written twice; a finished run is never trained again, so a driver stopped and
started again continues the grid.
"""

import dataclasses
import os
import socket
import sys
import time
from collections.abc import Callable, Sequence


@dataclasses.dataclass(frozen=True)
class Job:
    """One cell of a grid.

    Attributes:
        key: unique name (a run directory).
        run: `(results of after, in order) -> result`; runs in the driver or a Ray worker,
            so it must pickle (module-level functions and `functools.partial`s of them).
        after: keys of the jobs whose results `run` needs.
        short: a job of seconds (an evaluation of a finished run): on Ray it starts before
            every ready training, so the checkpoint it reads is used while it exists and its
            result is kept with the run, not left to the grid's last hour.
    """

    key: str
    run: Callable
    after: tuple[str, ...] = ()
    short: bool = False


@dataclasses.dataclass(frozen=True, kw_only=True)
class RayOptions:
    """Where a study's runs go; the study modules inherit these as `--ray`, `--ray-address`,
    `--cpus-per-run`."""

    ray: bool = False
    """Run the grid on a local Ray instance (needs the extra: pip install -e ".[ray]")."""
    ray_address: str | None = None
    """Join the Ray cluster at HOST:PORT (implies --ray)."""
    cpus_per_run: int = 1
    """With Ray: CPUs of each run (its environments' and XLA's threads)."""

    # Times Ray retries a run whose worker died (it resumes from its latest checkpoint).
    RETRIES = 3

    @property
    def ray_enabled(self) -> bool:
        return self.ray or self.ray_address is not None


def train_run(config, train_fn=None, dependencies=()) -> str:
    """Trains, resumes or keeps (when finished) one run; returns its run directory. The job of
    every training cell of a grid (`dependencies`: the results `run_jobs` hands over)."""
    from experiments import io
    from experiments.loop import train

    del dependencies
    if not io.run_finished(config):
        resume = (config.run_dir / "checkpoints" / io.LATEST).exists()
        (train_fn or train)(dataclasses.replace(config, resume=resume))
    return str(config.run_dir)


def threads_for(options: RayOptions, config):
    """`config` with the environments' threads of one run on Ray (unchanged without Ray)."""
    if not options.ray_enabled:
        return config
    return dataclasses.replace(config, num_threads=options.cpus_per_run)


def check_jobs(jobs: Sequence[Job]) -> None:
    """Raises ValueError for a repeated key or a dependency not listed before its job."""
    seen = set()
    for job in jobs:
        if job.key in seen:
            raise ValueError(f"job {job.key} is listed twice")
        missing = [key for key in job.after if key not in seen]
        if missing:
            raise ValueError(f"job {job.key} needs {missing[0]}, which is not listed before it")
        seen.add(job.key)


def run_jobs(jobs: Sequence[Job], options: RayOptions | None = None) -> dict:
    """Runs every job (sequentially, or on Ray with `options.enabled`).

    Returns:
        `{key: result}`.

    Raises:
        ValueError: a bad grid, no Ray installed, or an unreachable cluster.
        RuntimeError: jobs that failed (after Ray's retries), named.
    """
    check_jobs(jobs)
    options = options or RayOptions()
    if not options.ray_enabled:
        results = {}
        for number, job in enumerate(jobs, 1):
            results[job.key] = job.run([results[key] for key in job.after])
            print(f"[{number}/{len(jobs)}] done {job.key}", flush=True)
        return results
    return _run_on_ray(jobs, options)


# The local raylet reads it when it starts (Ray's `worker_niceness`, 15 by default).
WORKER_NICENESS = "RAY_worker_niceness"


def _execute(run, *dependencies):
    return run(list(dependencies))


def _check_address(address: str, timeout: float = 5.0) -> None:
    """A ValueError unless HOST:PORT accepts a connection (Ray itself would wait long)."""
    host, _, port = address.rpartition(":")
    if address == "auto":
        return
    if not host or not port.isdigit():
        raise ValueError(f"--ray-address must be HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as error:
        raise ValueError(f"cannot reach a Ray cluster at {address}: {error}") from None


def thread_environment(cpus: int) -> dict:
    """Environment variables that keep one run's XLA within its `cpus`."""
    flags = os.environ.get("XLA_FLAGS", "")
    if cpus == 1:
        flags += " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    return {"XLA_FLAGS": flags.strip(), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def connect(options: RayOptions) -> bool:
    """Starts a local Ray instance or joins `options.ray_address`, unless Ray is already
    initialised in this process. Returns whether it was started here (to shut down after).
    A local instance's workers run at the driver's priority (`RAY_worker_niceness` 0 unless it
    is set); a cluster's are as the cluster was started.

    Raises:
        ValueError: no Ray installed, a bad or unreachable address, bad CPUs per run.
    """
    try:
        import ray
    except ImportError:
        raise ValueError('--ray needs Ray: pip install -e ".[ray]"') from None
    if options.cpus_per_run < 1:
        raise ValueError(f"cpus_per_run must be positive, got {options.cpus_per_run}")
    if options.ray_address is not None:
        _check_address(options.ray_address)
    if ray.is_initialized():
        return False
    if options.ray_address is None:
        # Ray starts a local instance's workers at nice 15, below the driver: beside any other
        # work on the machine (another run, a test worker) they got a few percent of a core, and
        # a tiny job's first task took 146 s instead of 12. A grid's runs are its work.
        os.environ.setdefault(WORKER_NICENESS, "0")
    here = os.getcwd()
    runtime_env = {
        "env_vars": {
            **thread_environment(options.cpus_per_run),
            # Workers import the project from the driver's checkout, as the driver does.
            "PYTHONPATH": os.pathsep.join([here, *sys.path[1:]]),
        }
    }
    ray.init(
        address=options.ray_address,
        runtime_env=runtime_env,
        include_dashboard=False,
        log_to_driver=False,
        configure_logging=False,
    )
    return True


def chain_lengths(jobs: Sequence[Job]) -> dict[str, int]:
    """Each job's longest chain of jobs that wait on it, itself included (1: nothing waits)."""
    waiting_on = {job.key: [] for job in jobs}
    for job in jobs:
        for key in job.after:
            waiting_on[key].append(job.key)
    length = {}
    for job in reversed(jobs):  # a job's dependents are listed after it (`check_jobs`)
        length[job.key] = 1 + max((length[key] for key in waiting_on[job.key]), default=0)
    return length


def by_priority(jobs: Sequence[Job]) -> list[Job]:
    """The jobs: short ones first, then those with the longest chain after them (a grid's
    last hours are not one chain on one core while the others idle), then in the grid's
    order."""
    length = chain_lengths(jobs)
    # stable: the grid's order next
    return sorted(jobs, key=lambda job: (not job.short, -length[job.key]))


def _run_on_ray(jobs: Sequence[Job], options: RayOptions) -> dict:
    """Keeps as many runs in flight as the cluster has room for (asked again as runs finish,
    so a cluster that grows is used), each started when its dependencies are done, the ready
    one with the longest chain after it first: Ray's own queue runs ready tasks in the order
    they became ready, which can leave a long chain to the end."""
    started = connect(options)
    import ray

    try:
        remote = ray.remote(num_cpus=options.cpus_per_run, max_retries=options.RETRIES)(_execute)
        results, failed, failed_keys = {}, [], set()
        waiting, in_flight = by_priority(jobs), {}  # the ready ones are started in this order
        begin = time.perf_counter()

        def report(verdict, key):
            queued = sum(all(k in results for k in job.after) for job in waiting)
            print(
                f"[{time.perf_counter() - begin:6.0f}s] {verdict} {key}: {len(results)} done, "
                f"{len(in_flight) + queued} running or queued, {len(failed)} failed, "
                f"{len(waiting) - queued} waiting",
                flush=True,
            )

        while waiting or in_flight:
            for job in [job for job in waiting if any(k in failed_keys for k in job.after)]:
                waiting.remove(job)  # a dependency failed: it cannot run
                failed.append(f"{job.key}: a run it needs failed")
                failed_keys.add(job.key)
                report("FAILED", job.key)
            room = int(ray.cluster_resources().get("CPU", 1) // options.cpus_per_run)
            ready = [job for job in waiting if all(k in results for k in job.after)]
            for job in ready[: max(1, room) - len(in_flight)]:
                waiting.remove(job)
                ref = remote.remote(job.run, *[results[key] for key in job.after])
                in_flight[ref] = job.key
            if not in_flight:
                continue
            done, _ = ray.wait(list(in_flight), num_returns=1)
            key = in_flight.pop(done[0])
            try:
                results[key] = ray.get(done[0])
                verdict = "done"
            except Exception as error:  # a run that failed after its retries
                failed.append(f"{key}: {type(error).__name__}")
                failed_keys.add(key)
                verdict = "FAILED"
            report(verdict, key)
        if failed:
            raise RuntimeError(f"{len(failed)} runs failed: " + "; ".join(failed))
        return results
    finally:
        if started:
            ray.shutdown()
