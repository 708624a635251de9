"""Success-rate curves of runs: `python -m experiments.plot runs/fetch_push/default ...`.

Each argument is a run directory (with metrics.jsonl) or a folder of `seed_*` runs; runs in one
folder are one curve: the mean over seeds (over the epochs all seeds ran; a seed that stopped
because it reached its `stop_at_success` counts at its final value after it stopped) with the
min-max spread shaded, and each seed as a thin line. Two panels: against environment steps and
against wall-clock minutes.
"""

import dataclasses
import json
import pathlib

import matplotlib
import tyro

from experiments import cli

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from experiments.io import reached_stop, read_metrics  # noqa: E402


def seed_runs(path: pathlib.Path) -> list[pathlib.Path]:
    """The runs of `path`: itself when it is a run directory, else its seed_* runs.

    Raises:
        FileNotFoundError: neither holds a metrics.jsonl.
    """
    path = pathlib.Path(path)
    if (path / "metrics.jsonl").exists():
        return [path]
    runs = sorted(p for p in path.glob("seed_*") if (p / "metrics.jsonl").exists())
    if not runs:
        raise FileNotFoundError(f"no metrics.jsonl in {path} or its seed_* folders")
    return runs


def curves(path: pathlib.Path, metric: str = "eval/success_rate"):
    """Per-seed (env_steps, minutes, values, stopped at its `stop_at_success`) of one curve.

    A seed that logs no `metric` at all (e.g. written before the metric existed) is left out.

    Raises:
        ValueError: no seed under `path` logs `metric`.
    """
    out = []
    for run in seed_runs(path):
        all_records = read_metrics(run)
        records = [r for r in all_records if metric in r]
        if not records:
            continue
        try:
            target = json.loads((run / "config.json").read_text()).get("stop_at_success")
        except (OSError, ValueError):
            target = None
        out.append(
            (
                np.array([r["env_steps"] for r in records], float),
                np.array([r["wall_clock"] / 60 for r in records], float),
                np.array([r[metric] for r in records], float),
                reached_stop(all_records[-1], target),
            )
        )
    if not out:
        raise ValueError(f"no run under {path} logs {metric!r}")
    return out


def _mean_curve(per_seed, x_index: int):
    """(x, values [seeds, epochs]) over the epochs every seed ran or finished; a seed that
    stopped at its target is extended with its final value (and x with the longest seed's)."""
    longest = max(per_seed, key=lambda c: len(c[2]))
    length = min((len(c[2]) for c in per_seed if not c[3]), default=len(longest[2]))
    xs, values = [], []
    for c in per_seed:
        held = length - len(c[2][:length])  # epochs after a seed stopped at its target
        xs.append(np.concatenate([c[x_index][:length], longest[x_index][len(c[2]) : length]]))
        values.append(np.concatenate([c[2][:length], np.full(held, c[2][-1])]))
    return np.mean(xs, axis=0), np.stack(values)


def plot_runs(
    paths,
    out: pathlib.Path,
    labels: list[str] | None = None,
    metric: str = "eval/success_rate",
    title: str | None = None,
    ymax: float | None = None,
) -> pathlib.Path:
    """Draws one curve per path against env steps and minutes; writes a PNG. Success rates are
    drawn on [0, 1] unless `ymax` sets the top of the y axis (any metric)."""
    if ymax is not None and not ymax > 0:
        raise ValueError(f"ymax must be a positive number, got {ymax}")
    if labels and len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} paths; give one label per path")
    figure, axes = plt.subplots(1, 2, figsize=(11, 4))
    for index, path in enumerate(paths):
        per_seed = curves(path, metric)
        label = labels[index] if labels else f"{pathlib.Path(path).name} ({len(per_seed)} seeds)"
        for axis, x_index in ((axes[0], 0), (axes[1], 1)):
            x, values = _mean_curve(per_seed, x_index)
            (line,) = axis.plot(x, values.mean(axis=0), label=label)
            if len(per_seed) > 1:
                axis.fill_between(
                    x, values.min(0), values.max(0), alpha=0.2, color=line.get_color()
                )
                # Seeds that ran longer (others stopped early) are drawn on alone, thin.
                for seed_curve in per_seed:
                    axis.plot(
                        seed_curve[x_index],
                        seed_curve[2],
                        lw=0.7,
                        alpha=0.6,
                        color=line.get_color(),
                    )
    axes[0].set_xlabel("environment steps")
    axes[1].set_xlabel("wall-clock minutes")
    full_range = metric.endswith("success_rate") and ymax is None
    top = 1.0 if full_range else ymax
    for axis in axes:
        axis.set_ylabel(metric)
        if top is not None:
            axis.set_ylim(-0.02 * top, 1.02 * top)
        axis.grid(alpha=0.3)
    axes[0].legend(loc="lower right" if full_range else "best", fontsize=8)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlotConfig:
    """Which runs to plot."""

    paths: tyro.conf.Positional[tuple[pathlib.Path, ...]]
    """Run directories or folders of seed_* runs; each is one curve."""
    out: pathlib.Path = pathlib.Path("runs/plots/success_rate.png")
    """Output PNG."""
    labels: tuple[str, ...] | None = None
    """Curve labels, one per path."""
    metric: str = "eval/success_rate"
    """Metric to plot from metrics.jsonl."""
    title: str | None = None
    """Figure title."""
    ymax: float | None = None
    """Top of the y axis (success rates default to 1: set it lower for a task that stays low)."""


def main(config: PlotConfig) -> pathlib.Path:
    out = plot_runs(
        list(config.paths),
        config.out,
        list(config.labels or []) or None,
        config.metric,
        config.title,
        config.ymax,
    )
    print(f"wrote {out}")
    return out


if __name__ == "__main__":
    cli.run(main, PlotConfig)
