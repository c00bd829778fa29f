"""Compare a kernel module (double or float build) with the oracle on random points."""
from __future__ import annotations

import numpy as np
from oracle import paper
from sampling import sample


def as_tuple(x):
    return x if isinstance(x, tuple) else (x,)


def round_to_float32(args):
    """The float build sees float32-rounded inputs; give the oracle the same ones."""
    out = []
    for a in args:
        if isinstance(a, (bool, np.bool_)):
            out.append(bool(a))
        elif isinstance(a, np.ndarray):
            out.append(a.astype(np.float32).astype(np.float64))
        else:
            out.append(float(np.float32(a)))
    return tuple(out)


def relative_error(got, want) -> float:
    """max |got - want| / max(|want|, 1e-3) over every output of a kernel (norm-wise, inf-norm)."""
    worst = 0.0
    for g, w in zip(as_tuple(got), as_tuple(want)):
        g, w = np.asarray(g, float), np.asarray(w, float)
        if g.shape != w.shape:
            raise AssertionError(f"shape {g.shape} != oracle shape {w.shape}")
        scale = max(np.max(np.abs(w)), 1e-3)
        worst = max(worst, float(np.max(np.abs(g - w)) / scale))
    return worst


def worst_error(module, name: str, n: int, seed: int, float_inputs: bool = False):
    """Largest relative error of module.<name> against paper.<name> over n random points."""
    rng = np.random.default_rng(seed)
    worst, where = 0.0, None
    for _ in range(n):
        args = sample(name, rng)
        if float_inputs:
            args = round_to_float32(args)
        err = relative_error(getattr(module, name)(*args), getattr(paper, name)(*args))
        if err > worst:
            worst, where = err, args
    return worst, where
