"""Optional bridges to other tools' data and simulators.  Each module imports its third-party package lazily,
so `import certroa` never needs them; a missing one raises a `CertroaError` naming the extra to install
(`CaseError` for the network readers, `DependencyError` for ANDES).

- `network_data`: MATPOWER `.m` (matpowercaseframes), PYPOWER dicts and pandapower nets as `PowerCase`.
- `power_flow`: the Newton-Raphson power flow that gives the operating point.
- `import_network`: `PowerCase` + GFM parameters -> a certroa case file (`certroa import`).
- `andes`: the ANDES power-system simulator (swing mapping, GENCLS/REGCV1 builds, `AndesOracle`).
"""
