"""Position-level forward kinematics of the deformed arm (for figures, logs and checks).

This is written independently of the velocity-level kernel in
:mod:`fem_model.dynamics`, so the tests can check one against the other.
"""

from __future__ import annotations

import numpy as np

from fem_model.arm import ArmModel
from fem_model.beam import deflection_along


def link_points(model: ArmModel, q: np.ndarray, x_fraction: np.ndarray) -> list[np.ndarray]:
    """World positions of material points on every deformed link.

    Parameters
    ----------
    model : ArmModel
    q : ndarray, shape (n_q,)
        Generalized coordinates.
    x_fraction : ndarray, shape (k,)
        Abscissae as fractions of each link's length, in [0, 1].

    Returns
    -------
    list of ndarray, each shape (k, 2)
        Points [m] of link 1..N.
    """
    q = np.asarray(q, dtype=float)
    x_fraction = np.asarray(x_fraction, dtype=float)
    origin = q[:2].copy()
    phi = 0.0
    out = []
    for i, spec in enumerate(model.links):
        phi += q[model.theta_index[i]]
        delta = q[model.link_flex_slice(i)]
        x = x_fraction * spec.length_m
        v = deflection_along(model.nodal_flexural(i, delta), spec.length_m, spec.n_elements, x)
        c, s = np.cos(phi), np.sin(phi)
        pts = origin + np.stack([c * x - s * v, s * x + c * v], axis=-1)
        out.append(pts)
        tip_v = delta[-2]
        origin = origin + np.array([c * spec.length_m - s * tip_v, s * spec.length_m + c * tip_v])
        phi += delta[-1]
    return out

