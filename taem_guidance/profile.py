"""The angle-of-attack profile of the thesis (Sec. 2.4, 3.1): deviations from alpha*(Mach) at nodes.

alpha(e) = alpha*(Mach) + dalpha(e), with dalpha piecewise linear between N nodes evenly spaced
in energy height from the A&L-interface energy e_f to the current energy e_0, held constant
outside them (lininterp.m). Energies in ft, deviations in deg.
"""

import numpy as np
from numba import njit


def node_energies_ft(initial_energy_ft: float, final_energy_ft: float, node_count: int) -> np.ndarray:
    """Ascending node energies, linspace(e_f, e_0, N) as in RangeOpt.m; one node sits at e_0."""
    if node_count < 1:
        raise ValueError(f"node_count must be at least 1, got {node_count}")
    if node_count == 1:
        return np.array([float(initial_energy_ft)])
    return np.linspace(final_energy_ft, initial_energy_ft, node_count)


@njit(cache=True)
def deviation_at(energy_ft, node_energies_ft, deviations_deg):
    """Deviation (deg) at a scalar energy for a batch of profiles ``deviations_deg`` of shape (B, N)."""
    last = node_energies_ft.size - 1
    if energy_ft <= node_energies_ft[0]:
        return deviations_deg[:, 0].copy()
    if energy_ft >= node_energies_ft[last]:
        return deviations_deg[:, last].copy()
    j = np.searchsorted(node_energies_ft, energy_ft, side="right") - 1
    weight = (energy_ft - node_energies_ft[j]) / (node_energies_ft[j + 1] - node_energies_ft[j])
    return (1.0 - weight) * deviations_deg[:, j] + weight * deviations_deg[:, j + 1]


def resample(node_energies_ft: np.ndarray, deviations_deg: np.ndarray, new_node_energies_ft: np.ndarray) -> np.ndarray:
    """The profile's deviations at new node energies: the thesis's "inherited initials" warm start.

    Beyond the old nodes the end values are held, as the profile itself does.
    """
    return np.interp(new_node_energies_ft, node_energies_ft, deviations_deg)
