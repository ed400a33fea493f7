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


@njit(cache=True, inline="always")
def node_interval(energy_ft, node_energies_ft):
    """Where the profile is read at a scalar energy: (j, w) with dalpha(e) = (1 - w) dalpha_j + w dalpha_{j+1}
    (j = 0 and w = 0 for one node; ends held), so d dalpha(e) / d dalpha_j = 1 - w and / d dalpha_{j+1} = w."""
    last = node_energies_ft.size - 1
    if last == 0 or energy_ft <= node_energies_ft[0]:
        return 0, 0.0
    if energy_ft >= node_energies_ft[last]:
        return last - 1, 1.0
    low, high = 0, last
    while high - low > 1:  # bisection: node_energies_ft[low] <= energy_ft < node_energies_ft[high]
        middle = (low + high) // 2
        if energy_ft >= node_energies_ft[middle]:
            low = middle
        else:
            high = middle
    return low, (energy_ft - node_energies_ft[low]) / (node_energies_ft[low + 1] - node_energies_ft[low])


@njit(cache=True, inline="always")
def interpolated_deviation(deviations_deg, j, w):
    """The deviation (deg) of one profile (1-D ``deviations_deg``) read at ``node_interval``'s (j, w)."""
    if w == 0.0:
        return deviations_deg[j]
    if w == 1.0:
        return deviations_deg[j + 1]
    return (1.0 - w) * deviations_deg[j] + w * deviations_deg[j + 1]


def resample(node_energies_ft: np.ndarray, deviations_deg: np.ndarray, new_node_energies_ft: np.ndarray) -> np.ndarray:
    """The profile's deviations at new node energies: the thesis's "inherited initials" warm start.

    Beyond the old nodes the end values are held, as the profile itself does.
    """
    return np.interp(new_node_energies_ft, node_energies_ft, deviations_deg)
