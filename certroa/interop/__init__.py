"""Optional bridges to other tools' data.  Each module imports its third-party package lazily, so
`import certroa` never needs them; a missing one raises `CaseError` naming the extra to install.

- `network_data`: MATPOWER `.m` (matpowercaseframes), PYPOWER dicts and pandapower nets as `PowerCase`.
- `power_flow`: the Newton-Raphson power flow that gives the operating point.
- `import_network`: `PowerCase` + GFM parameters -> a certroa case file (`certroa import`).
"""
