"""The SEP a GFM case must have, computed from pandapower's own power flow (independent of certroa's)."""

import numpy as np


def expected_coi_angles(net, table):
    """EMF angles behind X_int from pandapower's own power-flow results (runpp), in the COI frame, bus order."""
    import pandapower as pp

    pp.runpp(net, tolerance_mva=1e-10, numba=False)
    gens = [(int(b) + 1, p, q) for b, p, q in zip(net.gen.bus, net.res_gen.p_mw, net.res_gen.q_mvar, strict=True)]
    gens += [(int(b) + 1, p, q) for b, p, q in zip(net.ext_grid.bus, net.res_ext_grid.p_mw, net.res_ext_grid.q_mvar,
                                                     strict=True)]
    rows = {g["bus"]: g for g in table["generator"]}
    heaviest = max(rows, key=lambda b: rows[b]["H"])
    gens = sorted(gens, key=lambda g: (g[0] == heaviest, g[0]))
    ang, M = [], []
    for bus, p, q in gens:
        vm, va = net.res_bus.vm_pu[bus - 1], np.radians(net.res_bus.va_degree[bus - 1])
        V = vm * np.exp(1j * va)
        ang.append(np.angle(V + 1j * rows[bus]["X_int"] * np.conj((p + 1j * q) / net.sn_mva / V)))
        M.append(2 * rows[bus]["H"])
    ang, M = np.array(ang), np.array(M)
    return ang - M @ ang / M.sum()
