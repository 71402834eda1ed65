"""Which pool candidates each chain plays: IROC per chain, with the scenario's k rule."""

from __future__ import annotations

import numpy as np

from planecal.calib.design.pool import PoolPostures
from planecal.config import SelectionConfig
from planecal.selection import ModelSelection, SelectionOptions, select_model


def choose_k(sel: ModelSelection, config: SelectionConfig) -> int:
    """Postures to play for one chain under ``config.k_rule``, capped at ``max_per_chain``.

    Never below the first ranked prefix that identifies every base parameter (O1 > 0).
    """
    k = {"full_pool": sel.iroc.k_full_pool, "global": sel.iroc.k,
         "paper": sel.iroc.k_paper}[config.k_rule]
    first_regular = int(np.flatnonzero(sel.iroc.o1_curve > 0)[0]) + 1
    return int(max(min(k, config.max_per_chain), first_regular))


def select_chain(pool: PoolPostures, side: str, config: SelectionConfig,
                 seed: int) -> tuple[ModelSelection, np.ndarray, dict]:
    """IROC (and DETMAX at the same k, for the record) for one chain.

    Returns:
        The selection, the pool rows to play (best ranked first), and a JSON summary with
        ``k``, ``O1``, ``bound_O1``, ``efficiency`` of the rows played.
    """
    opts = SelectionOptions(weighting=config.weighting, efficiency=config.efficiency,
                            rule="global", restarts=0, seed=seed)
    sel = select_model(pool, side, opts)
    k = choose_k(sel, config)
    detmax = None
    if config.detmax_restarts > 0:
        from planecal.calib.design.detmax import detmax as run_detmax

        detmax = run_detmax(sel.info, k, restarts=config.detmax_restarts, seed=seed)
        sel = ModelSelection(sel.name, sel.pool_idx, sel.info, sel.iroc, detmax)
    o1_k = float(sel.iroc.o1_curve[k - 1])
    rows = sel.pool_idx[sel.iroc.order[:k]]
    summary = {
        "k": k, "k_rule": config.k_rule, "O1": o1_k, "bound_O1": sel.iroc.design.bound_o1,
        "efficiency": o1_k / sel.iroc.design.bound_o1, "n_base": sel.info.n_base,
        "n_candidates": sel.info.n_candidates, "O1_full_pool": float(sel.iroc.o1_curve[-1]),
        "k_full_pool": sel.iroc.k_full_pool, "k_global": sel.iroc.k, "k_paper": sel.iroc.k_paper,
        "seconds": sel.iroc.seconds, "pool_rows": rows.tolist(),
        "ranked_rows": sel.pool_idx[sel.iroc.order].tolist(),
    }
    if detmax is not None:
        summary["detmax"] = {**detmax.to_json_dict(), "iroc_over_detmax": o1_k / detmax.best.o1}
    return sel, rows, summary
