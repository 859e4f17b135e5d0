"""certroa cases in ANDES (https://github.com/CURENT/andes): the same swing model in an independent simulator,
and grid-forming converter models with inner loops behind the same oracle interface.

Install with `pip install 'certroa[andes]'` (ANDES >= 2.0; it needs Python >= 3.11).  Importing this package
does not import ANDES; the functions that need it do, and raise `certroa.errors.DependencyError` without it.

The two per-unit swing equations
--------------------------------
certroa (`certroa.systems.network`, paper eqs. swing1-Pe), time t in seconds, per unit i:

    delta_i' = w_i,            M_i w_i' = P_i - Pe_i(delta) - D_i w_i,       M_i = 2 H_i,

`w_i` the frequency deviation in rad per certroa second; the state is the COI-referenced angle deviation
from the post-fault SEP and the COI frequency deviation (`x = [dd_1..dd_{N-1}, nu_1..nu_{N-1}]`).

ANDES `GENCLS` (and the swing block of `REGCV1`), time tau in seconds, speed omega in p.u.:

    delta_i' = omega_b (omega_i - 1),   M^A_i omega_i' = tm_i - te_i - D^A_i (omega_i - 1),   omega_b = 2 pi fn.

The two differ by the factor omega_b in the angle equation, so they agree only on different clocks.  With

    kappa = sqrt(omega_b),   t = kappa tau,   w = kappa (omega - 1),   M^A = 2 H,   D^A = kappa D,

ANDES' equations become certroa's exactly: d delta/dt = omega_b (omega - 1) / kappa = w and
dw/dt = kappa d omega/dtau / kappa = (P - Pe - kappa D (omega - 1)) / M = (P - Pe - D w) / M.  So a case keeps
its inertia H (the case's H is the unit's H in ANDES), its damping is scaled by kappa (19.42 at 60 Hz), and one
certroa second is 1/kappa = 51.5 ms of simulated (physical) time: the oracle's 142-182 s horizons are 7.3-9.4 s
of ANDES time, and the swing modes of the paper's cases sit at 1-4 Hz, where VSM swing modes of real
converters are.  (`fn = 1 / (2 pi)` gives kappa = 1: the same clock, the case's D unscaled.)  Mechanical power
`tm_i = P_i` is the case's setpoint, written over the value ANDES initialises from its power flow, and
`te_i = Pe_i`: `GENCLS` uses the flux model without speed terms (`Flux0`) and `ra = 0`.

Network data: buses = units (plus the infinite bus of a SMIB case, an ANDES `Slack` that stays a stiff source in
the time-domain run), lines with R, X and total charging `b = 2 B_half`, unit shunts as `Shunt(g, b)`, no
loads.  Every unit is a `GENCLS` whose internal EMF is the case's `E` behind `xd1 = 1e-6` p.u.: ANDES needs
some impedance between the EMF and the bus; the extra series reactance changes the network by about
`xd1 * |Y|` relative (< 1e-5 for the paper's lines, X >= 0.4 p.u.), far below the tolerances we test.  ANDES
itself adds 1e-8 to every line's r and x.  The SMIB case (Pmax = E V / X) becomes E = V = 1, X = 1 / Pmax.
"""

from certroa.interop.andes.build import build_system
from certroa.interop.andes.mapping import GridData, SwingScale, grid_data, machine_states, reduced_states
from certroa.interop.andes.oracle import REGCV1_TUNING, AndesOracle
from certroa.interop.andes.simulate import AndesSimulator

__all__ = ["AndesOracle", "AndesSimulator", "REGCV1_TUNING", "GridData", "SwingScale", "build_system", "grid_data",
           "machine_states", "reduced_states"]
