"""Carrying saved networks to a task of other sizes through a feature map.

Every network here (actor, critics, the CVAE's encoder, prior and decoder, for DDPG and SAC)
takes the normalised condition [observation, goal] as the first rows of its first layer's input,
then whatever else it takes (an action, a latent). `carry_params` rebuilds each first layer for
the target's condition (`tasks.common.features.FeatureMap.condition_rows`): rows of shared
features are the trained ones, rows of features the source lacks start at zero (the carried
network first computes what it computed on the shared features, and learns the new rows on the
target), the other rows follow unchanged. Adam's moments of those weights are carried the same
way. `carry_stats` does the same for the normaliser's per-feature sums; a new feature starts as
if its values had had mean 0 and variance 1 over the source's count.
"""

import numpy as np

from agents.checkpoint import SavedTree

FIRST_LAYER = "linear_0']['w']"


def carry_params(saved: SavedTree, rows: np.ndarray, source_condition: int) -> SavedTree:
    """`saved` (network parameters, or a state holding them and their optimiser moments) with
    every first-layer weight [source_condition + extra, H] rebuilt as
    [len(rows) + extra, H] for the target's condition.

    Raises:
        ValueError: a first layer narrower than the source's condition.
    """
    rows = np.asarray(rows)
    kept = rows >= 0
    leaves = []
    for path, leaf in zip(saved.paths, saved.leaves):
        if path.endswith(FIRST_LAYER):
            leaf = np.asarray(leaf)
            if leaf.ndim != 2 or leaf.shape[0] < source_condition:
                raise ValueError(
                    f"first layer {path} has shape {leaf.shape}; expected at least "
                    f"{source_condition} input rows"
                )
            new = np.zeros((len(rows) + leaf.shape[0] - source_condition, leaf.shape[1]))
            new = new.astype(leaf.dtype)
            new[: len(rows)][kept] = leaf[rows[kept]]
            new[len(rows) :] = leaf[source_condition:]
            leaf = new
        leaves.append(leaf)
    return SavedTree(saved.paths, tuple(leaves))


def carry_stats(saved: SavedTree, index: np.ndarray) -> SavedTree:
    """Normaliser statistics (`count`, `total`, `total_squares`) of the source's features as
    the target's: shared features keep their sums, new ones get mean 0 and variance 1."""
    tree = saved.as_dict()
    count = np.asarray(tree[".count"])
    index = np.asarray(index)
    kept = index >= 0
    leaves = []
    for path, leaf in zip(saved.paths, saved.leaves):
        if path in (".total", ".total_squares"):
            leaf = np.asarray(leaf)
            fill = 0.0 if path == ".total" else float(count)
            new = np.full(leaf.shape[:-1] + (len(index),), fill, leaf.dtype)
            new[..., kept] = leaf[..., index[kept]]
            leaf = new
        leaves.append(leaf)
    return SavedTree(saved.paths, tuple(leaves))
