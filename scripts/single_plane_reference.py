"""Write tests/data/single_plane_reference.npz: the single-plane model's numbers at one commit.

The multi-plane model must leave the single-plane (table) numbers bit-identical; this file was
written at a6a8d7f, before the model knew more than one plane, and `tests/test_planes.py`
compares today's numbers with it exactly (``np.array_equal``).

Usage: ``.venv/bin/python scripts/single_plane_reference.py [--out PATH]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from planecal import calib

DEFAULT_OUT = Path("tests/data/single_plane_reference.npz")


def reference() -> dict[str, np.ndarray]:
    """Measurements, Jacobians and base parameters of the nominal two-chain table model."""
    model = calib.build_model()
    post = calib.random_contact_postures(model, 6, seed=11)
    x = calib.GeometricErrors.sample(5).vector(model.space)
    st = model.evaluate(post, x)
    base = calib.analyse(model, n_per_chain=40, seed=3)
    out = {f"Q_{s}": post[s] for s in model.space.chains}
    out.update(x=x, y=st.y, J_x=st.J_x, J_q=st.J_q)
    out.update(independent=base.independent, A=base.A, diag_r=base.diag_r)
    return out


def main() -> None:
    """Write the reference file."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = p.parse_args()
    np.savez_compressed(args.out, **reference())
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
