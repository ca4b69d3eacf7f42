#!/usr/bin/python3
"""Which of a dataset's states a synthetic file kept, split by whether the data's own transition
from the state ends its episode.

A one-step augmenter (hipode-augment's default, --horizon 1) starts each synthetic row at a dataset
state, so the rows' observations say which states kept a transition and which lost all theirs to the
forward check. Where the kept share differs between states that fall and states that do not, the
synthetic data holds another share of falls than the data (docs/evidence.md, hopper-random). A row
whose observation is no dataset state (a multi-step rollout's later steps) is counted apart.

    deploy/experiments/acceptance.py --real data/hopper-random.hdf5 \\
        work/evidence/synthetic/hopper-random/hipode-a0.hdf5 work/evidence/synthetic/hopper-random/nov-a0.hdf5
"""
import argparse
import sys

import h5py
import numpy as np


def row_keys(observations: np.ndarray) -> np.ndarray:
    """One opaque value per row, equal for rows of equal bytes (to match rows by content)."""
    rows = np.ascontiguousarray(observations)
    return rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()


def read(path: str, *keys: str):
    try:
        with h5py.File(path, "r") as f:
            missing = [k for k in keys if k not in f]
            if missing:
                sys.exit(f"{path}: no dataset {', '.join(missing)} (not a D4RL file?)")
            return [f[k][:] for k in keys]
    except OSError as e:
        sys.exit(f"{path}: not a readable HDF5 file ({e})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--real", required=True, help="the dataset the files were made from (D4RL HDF5)")
    parser.add_argument("files", nargs="+", help="synthetic files (D4RL HDF5)")
    args = parser.parse_args()
    observations, terminals = read(args.real, "observations", "terminals")
    falls = terminals.astype(bool)
    real_keys = row_keys(observations)
    print(f"{args.real}: {len(real_keys)} states, {falls.sum()} of whose transitions end the episode "
          f"({falls.mean():.2%})")
    print("| file | rows | rows from no dataset state | states kept | kept where the data's transition ends "
          "the episode | kept elsewhere |")
    print("|---|---:|---:|---:|---:|---:|")
    for path in args.files:
        (synthetic,) = read(path, "observations")
        if synthetic.ndim != 2 or synthetic.shape[1] != observations.shape[1]:
            sys.exit(f"{path}: observations of shape {synthetic.shape}, the dataset's have {observations.shape[1]} "
                     "dimensions")
        synthetic_keys = row_keys(synthetic.astype(observations.dtype))
        kept = np.isin(real_keys, synthetic_keys)
        foreign = int((~np.isin(synthetic_keys, real_keys)).sum())
        kept_falls = f"{kept[falls].mean():.3f}" if falls.any() else "-"
        kept_else = f"{kept[~falls].mean():.3f}" if (~falls).any() else "-"
        print(f"| {path} | {len(synthetic_keys)} | {foreign} | {kept.mean():.3f} | {kept_falls} | {kept_else} |")


if __name__ == "__main__":
    main()
